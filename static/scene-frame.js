// Loaded first by viser's page when the service relays it (app/api/scene_relay.py), inside
// the console's iframes. It caps the frame rate the console asks for
// (?lcpMaxFps=N, on software rendering), counts the frames the view really draws, hides
// viser's own software-rendering notice (the console says it once, in its own words) and,
// in the camera view, viser's control panel. It reports the frame rate to the console.
(() => {
  "use strict";
  const params = new URLSearchParams(location.search);
  const maxFps = Math.min(60, Math.max(0, Number(params.get("lcpMaxFps")) || 0));
  const view = location.pathname.replace(/\/+$/, "").endsWith("/camera") ? "camera" : "cell";
  const period = maxFps > 0 ? 1000 / maxFps : 0; // [ms] between two frames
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

  // requestAnimationFrame, at most maxFps turns a second (every refresh without a cap).
  const nativeRequest = window.requestAnimationFrame.bind(window);
  let callbacks = new Map();
  let nextId = 1;
  let pending = false;
  let due = 0; // [ms] performance.now() of the next allowed turn
  function turn(time) {
    pending = false;
    if (period && time < due - TOLERANCE_MS) {
      pending = true;
      nativeRequest(turn);
      return;
    }
    due = due + period < time ? time + period : due + period;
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
