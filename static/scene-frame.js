// Loaded first by viser's page when the service relays it (app/api/scene_relay.py), inside
// the console's iframes. It caps the frame rate the console asks for
// (?lcpMaxFps=N, on software rendering: then also without multisampling, the two views in
// alternate refreshes), counts the frames the view really draws, hides
// viser's own software-rendering notice (the console says it once, in its own words) and,
// in the camera view, viser's control panel. It reports the frame rate to the console.
(() => {
  "use strict";
  const params = new URLSearchParams(location.search);
  const maxFps = Math.min(60, Math.max(0, Number(params.get("lcpMaxFps")) || 0));
  const view = location.pathname.replace(/\/+$/, "").endsWith("/camera") ? "camera" : "cell";
  const period = maxFps > 0 ? 1000 / maxFps : 0; // [ms] between two frames
  const phase = view === "camera" ? period / 2 : 0; // [ms] the camera view half a period later
  const TOLERANCE_MS = 8; // half a 60 Hz refresh: a frame due this soon runs now

  // viser (re)connects only while its document has the focus, meant to spare background
  // tabs; embedded in the console the focus is the console's, so a visible frame counts.
  Document.prototype.hasFocus = function () { return this.visibilityState === "visible"; };
  document.addEventListener("visibilitychange", () => window.dispatchEvent(new Event("focus")));

  // viser detects software WebGL through this extension and shows its own notice.
  for (const api of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!api) continue;
    const getExtension = api.prototype.getExtension;
    api.prototype.getExtension = function (name) {
      return name === "WEBGL_debug_renderer_info" ? null : getExtension.call(this, name);
    };
  }

  // On software rendering (the console then caps the frame rate) every pixel is shaded
  // by the CPU: no multisampling (four samples a pixel), and no copy of the drawing
  // buffer kept after each frame (viser asks for one, for screenshots the console never
  // takes).
  if (maxFps > 0) {
    const getContext = HTMLCanvasElement.prototype.getContext;
    HTMLCanvasElement.prototype.getContext = function (type, attributes) {
      if (type === "webgl" || type === "webgl2") {
        attributes = { ...attributes, antialias: false, preserveDrawingBuffer: false };
      }
      return getContext.call(this, type, attributes);
    };
  }

  // A frame counts when a draw call ran in the animation-frame turn.
  let drew = false;
  let frames = 0;
  for (const api of [window.WebGLRenderingContext, window.WebGL2RenderingContext]) {
    if (!api) continue;
    for (const name of ["drawArrays", "drawElements", "drawArraysInstanced",
      "drawElementsInstanced", "drawRangeElements"]) {
      const draw = api.prototype[name];
      if (!draw) continue;
      api.prototype[name] = function (...args) { drew = true; return draw.apply(this, args); };
    }
  }

  // requestAnimationFrame, at most one turn per slot of the period (every refresh without
  // a cap). The slots count on the clock all documents share (performance.timeOrigin),
  // the camera view's shifted by half a period: the two views draw in alternate refreshes,
  // never both in one, which keeps the CPU's bursts (and the console's input timer's
  // delays) shorter. Between slots a timer waits, not a request every refresh.
  const nativeRequest = window.requestAnimationFrame.bind(window);
  let callbacks = new Map();
  let nextId = 1;
  let pending = false;
  let lastSlot = -Infinity;
  function turn(time) {
    pending = false;
    if (period) {
      const slot = Math.floor((performance.timeOrigin + time + TOLERANCE_MS - phase) / period);
      if (slot <= lastSlot) { // wait (off the refresh loop) until just before the next slot
        const wait = (slot + 1) * period + phase - TOLERANCE_MS - (performance.timeOrigin + time);
        pending = true;
        setTimeout(() => nativeRequest(turn), Math.max(0, wait - TOLERANCE_MS));
        return;
      }
      lastSlot = slot;
    }
    const batch = callbacks;
    callbacks = new Map();
    drew = false;
    for (const callback of batch.values()) {
      try { callback(time); } catch (error) { setTimeout(() => { throw error; }); }
    }
    if (drew) frames += 1;
  }
  window.requestAnimationFrame = (callback) => {
    const id = nextId++;
    callbacks.set(id, callback);
    if (!pending) { pending = true; nativeRequest(turn); }
    return id;
  };
  window.cancelAnimationFrame = (id) => { callbacks.delete(id); };

  /** Frames drawn since the page loaded (read by the browser tests). */
  window.lcpSceneFrames = () => frames;

  // Tell the console how fast this view draws, every 2 s.
  let last = { frames: 0, at: performance.now() };
  setInterval(() => {
    const now = performance.now();
    const fps = ((frames - last.frames) * 1000) / (now - last.at);
    last = { frames, at: now };
    window.parent.postMessage({ type: "lcp-scene-fps", view, fps }, "*");
  }, 2000);

  if (view === "camera") { // a clean camera image: no control panel, no notices
    const style = document.createElement("style");
    style.textContent = "[data-floating-window], [data-dock-group], .mantine-Notifications-root"
      + " { display: none !important; }";
    document.documentElement.appendChild(style);
  }
})();
