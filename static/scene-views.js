// The console's two 3D views (#scene-frame: the cell, #camera-frame: the rendered camera
// view), shown or not ("Show 3D views"), each with its frame rate in the bar.
//
// The 3D views load from the other name of the loopback address (localhost for
// 127.0.0.1 and back): another site, so Chromium renders them in a process of their own
// and their WebGL never blocks this page's input loop. Cookies do not cross sites: the
// service gives the frames a ticket of this session in their path. Under any other host
// name the views stay on this origin (same process), with the software cap below.
// On software rendering (no usable GPU) they are capped to SOFTWARE_MAX_FPS, a quarter
// of the pixel ratio and no multisampling (static/scene-frame.js), which keeps the CPU
// for the rest; the console says so once. Measured in docs/performance.md ("Console
// with 3D views on software rendering").

import { $, show } from "/static/dom.js";
import { notice } from "/static/notices.js";
import { api, failure } from "/static/rest.js";

const SOFTWARE_MAX_FPS = 12; // [frames/s] each view's cap on software rendering
const SOFTWARE_DPR = 0.25; // the views' pixels per CSS pixel, in each direction
const SOFTWARE_RENDERERS = ["swiftshader", "llvmpipe", "softpipe", "software"]; // in WebGL's name
const SIBLING_HOSTS = { "127.0.0.1": "localhost", localhost: "127.0.0.1" };

/** The WebGL renderer's name and whether it renders in software. */
function webglRenderer() {
  try {
    const gl = document.createElement("canvas").getContext("webgl");
    const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
    const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
    if (gl) gl.getExtension("WEBGL_lose_context")?.loseContext();
    return { name, software: SOFTWARE_RENDERERS.some((s) => name.toLowerCase().includes(s)) };
  } catch {
    return { name: "", software: false };
  }
}

/** Where the 3D views load from: this service under its other loopback name, if any. */
function sceneOrigin() {
  const sibling = SIBLING_HOSTS[location.hostname];
  return sibling ? `${location.protocol}//${sibling}${location.port ? `:${location.port}` : ""}` : "";
}

/** The 3D views and their toggle. */
export class SceneViews {
  constructor() {
    this.renderer = webglRenderer();
    this.toggle = $("show-3d");
    $("render-note").textContent = "Your browser renders 3D in software (no GPU in use): the 3D views"
      + ` are limited to ${SOFTWARE_MAX_FPS} frames per second at a quarter of the resolution in each`
      + " direction, without shadows or anti-aliasing, to leave CPU for the joystick input. They"
      + " still cost much of a small machine's CPU: if the input age climbs towards 100 ms (the"
      + " robots then halt), turn them off with \"Show 3D views\".";
    // Each view reports its frame rate (static/scene-frame.js).
    window.addEventListener("message", (event) => {
      const frames = { cell: $("scene-frame"), camera: $("camera-frame") };
      const data = event.data;
      if (!data || data.type !== "lcp-scene-fps" || typeof data.fps !== "number") return;
      const frame = frames[data.view];
      if (!frame || event.source !== frame.contentWindow) return;
      show(`fps-${data.view}`, `${data.fps.toFixed(0)} fps`);
    });
    this.toggle.addEventListener("change", (event) => {
      localStorage.setItem("show-3d", event.target.checked ? "on" : "off");
      this.show(event.target.checked);
    });
  }

  /** On, unless the page's ``?views=off`` or the operator's last choice says off. */
  start() {
    this.toggle.checked = new URLSearchParams(location.search).get("views") !== "off"
      && localStorage.getItem("show-3d") !== "off";
    this.show(this.toggle.checked);
  }

  /** Show the views (each with a new ticket of this session), or blank them. */
  async show(on) {
    document.querySelector(".views").classList.toggle("off", !on);
    $("render-note").hidden = !(on && this.renderer.software);
    if (!on) {
      $("scene-frame").src = "about:blank";
      $("camera-frame").src = "about:blank";
      return;
    }
    const ticket = await api("POST", "/scene/tickets");
    if (!ticket.ok || !ticket.data) {
      notice(`the 3D views are unavailable: ${failure(ticket)}`, "alert");
      return;
    }
    const query = this.renderer.software ? `?lcpMaxFps=${SOFTWARE_MAX_FPS}&fixedDpr=${SOFTWARE_DPR}` : "";
    $("scene-frame").src = sceneOrigin() + ticket.data.cell + query;
    $("camera-frame").src = sceneOrigin() + ticket.data.camera + query;
  }
}
