// The operator console: login, the joystick websocket at 50 Hz, status, plots, notices.
import { combine, firstGamepad, readGamepad, readKeyboard } from "/static/input.js";
import { TimePlot } from "/static/plot.js";

const SEND_PERIOD_MS = 20; // 50 Hz, heartbeats included
const $ = (id) => document.getElementById(id);

const state = {
  ws: null, seq: 0, sent: new Map(), rtt: null, last: null, keys: new Set(),
  touch: { axes: { x: 0, y: 0, z: 0, yaw: 0, zoom: 0 }, deadman: false, estop: false },
  estopHeld: false, units: null, corrections: [], lastRevision: null, lastChange: -1e9,
  sender: null,
};

const zoomPlot = new TimePlot($("zoom-plot"), {
  span: 60, unit: "m",
  series: [
    { label: "actual", color: "#f08c1a" },
    { label: "commanded", color: "#4ea1ff" },
    { label: "nominal", color: "#666" },
  ],
});
const correctionsPlot = new TimePlot($("corrections-plot"), {
  span: 300, min: 0, series: [{ label: "per minute", color: "#46a758" }],
});

async function api(method, path, body) {
  const response = await fetch(path, {
    method, headers: body ? { "content-type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined, credentials: "same-origin",
  });
  let data = null;
  try { data = await response.json(); } catch { data = null; }
  return { ok: response.ok, status: response.status, data };
}

function notice(text) {
  const item = document.createElement("li");
  item.textContent = `${new Date().toLocaleTimeString()} ${text}`;
  $("notices").prepend(item);
  while ($("notices").children.length > 8) $("notices").lastChild.remove();
}

// -- login -------------------------------------------------------------------------------
async function boot() {
  const login = await api("GET", "/api/login");
  if (login.ok && login.data.logged_in) return startConsole(login.data.operator);
  $("login-view").hidden = false;
  $("console-view").hidden = true;
}

$("login-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const answer = await api("POST", "/api/login", {
    name: $("login-name").value, password: $("login-password").value,
  });
  if (!answer.ok) {
    $("login-error").textContent = (answer.data && answer.data.detail) || `login failed (${answer.status})`;
    return;
  }
  $("login-error").textContent = "";
  startConsole({ name: answer.data.operator, role: answer.data.role });
});

$("logout").addEventListener("click", async () => {
  await api("POST", "/api/logout");
  if (state.ws) state.ws.close();
  location.reload();
});

// -- console -----------------------------------------------------------------------------
async function startConsole(me) {
  $("login-view").hidden = true;
  $("console-view").hidden = false;
  $("st-operator").textContent = me.name;
  const tools = await api("GET", "/api/tools");
  const select = $("tool-select");
  select.replaceChildren(...(tools.data || []).map((t) => new Option(t.label, t.name)));
  const session = await api("GET", "/api/session");
  if (session.ok) select.value = session.data.tool;
  const show = $("show-3d");
  show.checked = new URLSearchParams(location.search).get("views") !== "off"
    && localStorage.getItem("show-3d") !== "off";
  showViews(show.checked);
  connect();
  if (!state.sender) state.sender = setInterval(sendInput, SEND_PERIOD_MS);
  requestAnimationFrame(drawPlots);
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  const ws = new WebSocket(`${scheme}//${location.host}/ws`);
  state.ws = ws;
  ws.onopen = () => { $("st-connection").textContent = "connected"; };
  ws.onclose = () => {
    $("st-connection").textContent = "offline";
    if (state.ws === ws) setTimeout(connect, 1000);
  };
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type === "state") onState(message);
    else if (message.type === "ack") onAck(message);
    else if (message.type === "control") notice(message.message);
    else if (message.type === "error") notice(`refused: ${message.message}`);
  };
}

function currentInput() {
  const pad = firstGamepad();
  $("gamepad-prompt").hidden = !!pad;
  return combine(pad ? readGamepad(pad) : null, readKeyboard(state.keys), state.touch);
}

function sendInput() {
  const input = currentInput();
  $("st-deadman").textContent = input.deadman ? "held" : "released";
  const ws = state.ws;
  if (!ws || ws.readyState !== WebSocket.OPEN) return;
  if (input.estop && !state.estopHeld) ws.send(JSON.stringify({ type: "estop" })); // pad B
  state.estopHeld = input.estop;
  const seq = state.seq++;
  state.sent.set(seq, performance.now());
  if (state.sent.size > 200) state.sent.delete(state.sent.keys().next().value);
  ws.send(JSON.stringify({ type: "input", seq, axes: input.axes, deadman: input.deadman }));
}

function onAck(message) {
  const sentAt = state.sent.get(message.seq);
  if (sentAt !== undefined) {
    state.rtt = performance.now() - sentAt;
    $("st-rtt").textContent = `${state.rtt.toFixed(1)} ms`;
  }
}

function onState(s) {
  state.last = s;
  const mode = $("st-mode");
  mode.textContent = s.mode;
  mode.className = `mode-${s.mode}`;
  $("halt-reason").textContent = s.halt_reason ? `Halted: ${s.halt_reason}` : "";
  $("st-input-age").textContent = s.input_age_ms === null ? "–" : `${s.input_age_ms.toFixed(0)} ms`;
  $("st-control").textContent = `${s.controller ? "you" : s.controller_name || "nobody"}`
    + ` · ${s.observers} observing`;
  $("st-late").textContent = String(s.late_ticks);
  $("st-operator").textContent = s.operator;
  $("st-tool").textContent = s.tool;
  $("st-zoom").textContent = `${s.zoom.actual.toFixed(3)} m`;
  $("st-learned").textContent = `${s.zoom.commanded.toFixed(3)} m (${s.zoom.learned_offset >= 0 ? "+" : ""}`
    + `${s.zoom.learned_offset.toFixed(3)})`;
  $("st-units").textContent = String(s.memory.units);
  $("take-control").disabled = s.controller;
  $("release-control").disabled = !s.controller;
  if (document.activeElement !== $("tool-select")) $("tool-select").value = s.tool;
  if (state.units !== null && s.memory.units > state.units) {
    notice(`the memory added a unit (${s.memory.units} now)`);
  }
  state.units = s.memory.units;
  zoomPlot.add(s.time, [s.zoom.actual, s.zoom.commanded, s.zoom.nominal]);
  // A correction is a run of memory revisions with no pause of 1 s or more inside it.
  if (state.lastRevision !== null && s.memory.revision > state.lastRevision) {
    if (s.time - state.lastChange >= 1.0) state.corrections.push(s.time);
    state.lastChange = s.time;
  }
  state.lastRevision = s.memory.revision;
  while (state.corrections.length && state.corrections[0] < s.time - 60) state.corrections.shift();
  correctionsPlot.add(s.time, [state.corrections.length]);
}

function drawPlots() {
  zoomPlot.draw();
  correctionsPlot.draw();
  requestAnimationFrame(drawPlots);
}

// The 3D views render in this page's process: on a machine without a GPU they can take
// so much of it that the joystick input goes stale (the robots then halt, safely). The
// operator can turn them off; the input loop then has the page to itself.
function showViews(on) {
  $("scene-frame").src = on ? "/scene/" : "about:blank";
  $("camera-frame").src = on ? "/scene/camera/" : "about:blank";
  document.querySelector(".views").classList.toggle("off", !on);
}
$("show-3d").addEventListener("change", (event) => {
  localStorage.setItem("show-3d", event.target.checked ? "on" : "off");
  showViews(event.target.checked);
});

// -- buttons -----------------------------------------------------------------------------
function sendMessage(message) {
  if (state.ws && state.ws.readyState === WebSocket.OPEN) {
    state.ws.send(JSON.stringify(message));
    return true;
  }
  return false;
}

async function estop() {
  if (!sendMessage({ type: "estop" })) await api("POST", "/api/estop");
}
$("estop").addEventListener("click", estop);
$("estop-reset").addEventListener("click", async () => {
  const answer = await api("POST", "/api/estop/reset");
  if (answer.ok) notice("e-stop reset: release and press the deadman to resume");
});
$("take-control").addEventListener("click", () => sendMessage({ type: "take_control" }));
$("release-control").addEventListener("click", () => sendMessage({ type: "release_control" }));
$("tool-select").addEventListener("change", async (event) => {
  const answer = await api("PUT", "/api/session", { tool: event.target.value });
  if (!answer.ok) {
    notice(`tool not changed: ${(answer.data && answer.data.detail) || answer.status}`);
    if (state.last) event.target.value = state.last.tool;
  }
});

// -- keyboard and touch ------------------------------------------------------------------
const KEYS = new Set(["KeyW", "KeyA", "KeyS", "KeyD", "KeyQ", "KeyE", "ArrowLeft", "ArrowRight",
  "ShiftLeft", "ShiftRight", "Space"]);
window.addEventListener("keydown", (event) => {
  if (event.target instanceof HTMLInputElement || event.target instanceof HTMLSelectElement) return;
  if (!KEYS.has(event.code)) return;
  event.preventDefault();
  // The e-stop acts on the key press itself, not on the next 50 Hz sample of the keys.
  if (event.code === "Space" && !event.repeat) estop();
  state.keys.add(event.code);
});
window.addEventListener("keyup", (event) => state.keys.delete(event.code));
window.addEventListener("blur", () => state.keys.clear()); // a lost focus releases everything

const deadman = $("touch-deadman");
const hold = (on) => { state.touch.deadman = on; deadman.classList.toggle("held", on); };
deadman.addEventListener("pointerdown", () => hold(true));
for (const type of ["pointerup", "pointerleave", "pointercancel"]) {
  deadman.addEventListener(type, () => hold(false));
}
for (const button of document.querySelectorAll(".pad button")) {
  const axis = button.dataset.axis, value = Number(button.dataset.value);
  button.addEventListener("pointerdown", () => { state.touch.axes[axis] = value; });
  for (const type of ["pointerup", "pointerleave", "pointercancel"]) {
    button.addEventListener(type, () => { state.touch.axes[axis] = 0; });
  }
}
window.addEventListener("gamepadconnected", (event) => notice(`gamepad connected: ${event.gamepad.id}`));
window.addEventListener("gamepaddisconnected", () => notice("gamepad disconnected"));

boot();
