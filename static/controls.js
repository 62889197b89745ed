// What the operator presses: the e-stop, control and tool buttons; the keyboard and the
// touch pad, sampled with the gamepad into one input (static/input.js).

import { combine, firstGamepad, readGamepad, readKeyboard } from "/static/input.js";
import { $, setOnce } from "/static/dom.js";
import { notice } from "/static/notices.js";
import { api, failure } from "/static/rest.js";

// The keys the console reads (static/input.js, readKeyboard): the page does not scroll on them.
const KEYS = new Set(["KeyW", "KeyA", "KeyS", "KeyD", "KeyQ", "KeyE", "KeyJ", "KeyL", "KeyI", "KeyK",
  "KeyU", "KeyO", "ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "ShiftLeft", "ShiftRight",
  "Space"]);

/**
 * Hold-to-act on a button with a mouse, a pen or a finger: pointer events where the
 * browser has them, touch events as well (some touch browsers send only those, and a
 * pointer that starts a scroll is cancelled). ``set(true)`` while held, ``set(false)``
 * when every pointer and finger is off it.
 */
function holdable(element, set) {
  const pointers = new Set(), touches = new Set();
  const update = () => set(pointers.size + touches.size > 0);
  element.addEventListener("pointerdown", (event) => {
    if (event.pointerType === "touch") return; // counted by the touch events
    pointers.add(event.pointerId);
    element.setPointerCapture?.(event.pointerId);
    update();
  });
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) {
    element.addEventListener(type, (event) => { pointers.delete(event.pointerId); update(); });
  }
  element.addEventListener("touchstart", (event) => {
    event.preventDefault(); // no emulated mouse events, no scrolling
    for (const touch of event.changedTouches) touches.add(touch.identifier);
    update();
  }, { passive: false });
  for (const type of ["touchend", "touchcancel"]) {
    element.addEventListener(type, (event) => {
      for (const touch of event.changedTouches) touches.delete(touch.identifier);
      update();
    });
  }
}

/** The console's controls. */
export class Controls {
  /**
   * @param {{link: import("/static/link.js").InputLink, onStopAsked: () => void}} parts
   *   ``onStopAsked``: the operator asked for a stop (an e-stop, a release of control)
   */
  constructor({ link, onStopAsked }) {
    this.link = link;
    this.onStopAsked = onStopAsked;
    this.keys = new Set(); // the codes of the KEYS held
    this.touch = { // the touch pad's input, as a source of combine()
      axes: { x: 0, y: 0, z: 0, yaw: 0, pitch: 0, zoom: 0, view_azimuth: 0, view_elevation: 0 },
      deadman: false, estop: false,
    };
    this.tool = null; // the mounted tool in the last state
    this.toolSelect = $("tool-select");
    this.wireButtons();
    this.wireKeyboard();
    this.wireTouch();
    window.addEventListener("gamepadconnected", (event) => notice(`gamepad connected: ${event.gamepad.id}`));
    window.addEventListener("gamepaddisconnected", () => notice("gamepad disconnected"));
  }

  /** The operator's input now, from the pad, the keyboard and the touch pad. */
  sample() {
    const pad = firstGamepad();
    if ($("gamepad-prompt").hidden !== !!pad) $("gamepad-prompt").hidden = !!pad;
    return combine(pad ? readGamepad(pad) : null, readKeyboard(this.keys), this.touch);
  }

  /** The tools to choose from, and the session's. */
  async loadTools() {
    const tools = await api("GET", "/api/tools");
    if (!tools.ok) notice(`cannot read the tools: ${failure(tools)}`, "alert");
    this.toolSelect.replaceChildren(...(Array.isArray(tools.data) ? tools.data : [])
      .map((t) => new Option(t.label, t.name)));
    const session = await api("GET", "/api/session");
    if (session.ok && session.data) this.toolSelect.value = session.data.tool;
    else notice(`cannot read the session: ${failure(session)}`, "alert");
  }

  /** A state: who may take or release control, and the mounted tool. */
  onState(s) {
    setOnce($("take-control"), "disabled", s.controller);
    setOnce($("release-control"), "disabled", !s.controller);
    if (document.activeElement !== this.toolSelect) setOnce(this.toolSelect, "value", s.tool);
    this.tool = s.tool;
  }

  /** The e-stop: by both input paths, or over REST without a websocket. */
  async estop() {
    this.onStopAsked();
    if (this.link.send({ type: "estop" })) return;
    const answer = await api("POST", "/api/estop");
    if (!answer.ok) {
      notice(`E-STOP NOT SENT: ${failure(answer)}. Use the cell's wired e-stop.`, "alert");
    } else {
      notice("e-stop latched (sent over REST)");
    }
  }

  wireButtons() {
    $("estop").addEventListener("click", () => this.estop());
    $("estop-reset").addEventListener("click", async () => {
      const answer = await api("POST", "/api/estop/reset");
      if (answer.ok) notice("e-stop reset: release and press the deadman to resume");
      else notice(`e-stop not reset: ${failure(answer)}`, "alert");
    });
    $("take-control").addEventListener("click", () => this.link.send({ type: "take_control" }));
    $("release-control").addEventListener("click", () => {
      this.onStopAsked();
      this.link.send({ type: "release_control" });
    });
    this.toolSelect.addEventListener("change", async (event) => {
      const answer = await api("PUT", "/api/session", { tool: event.target.value });
      if (!answer.ok) {
        notice(`tool not changed: ${failure(answer)}`, "alert");
        if (this.tool !== null) event.target.value = this.tool;
      }
    });
  }

  wireKeyboard() {
    window.addEventListener("keydown", (event) => {
      if (event.target instanceof HTMLInputElement || event.target instanceof HTMLSelectElement) return;
      if (!KEYS.has(event.code)) return;
      event.preventDefault();
      // The e-stop acts on the key press itself, not on the next 50 Hz sample of the keys.
      if (event.code === "Space" && !event.repeat) this.estop();
      this.keys.add(event.code);
    });
    window.addEventListener("keyup", (event) => this.keys.delete(event.code));
    window.addEventListener("blur", () => this.keys.clear()); // a lost focus releases everything
  }

  wireTouch() {
    const deadman = $("touch-deadman");
    holdable(deadman, (on) => { this.touch.deadman = on; deadman.classList.toggle("held", on); });
    for (const button of document.querySelectorAll(".pad button")) {
      const axis = button.dataset.axis, value = Number(button.dataset.value);
      holdable(button, (on) => {
        this.touch.axes[axis] = on ? value : 0;
        button.classList.toggle("held", on);
      });
    }
  }
}
