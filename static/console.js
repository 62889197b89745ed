// The operator console: login, the joystick websocket at 50 Hz, status, plots, notices.
import { combine, firstGamepad, readGamepad, readKeyboard } from "/static/input.js";
import { TimePlot } from "/static/plot.js";
import { CameraVideo } from "/static/video.js";
import { InputLink } from "/static/link.js";

const SEND_PERIOD_MS = 20; // 50 Hz, heartbeats included
const $ = (id) => document.getElementById(id);

const state = {
  ws: null, seq: 0, last: null, keys: new Set(), linkWarned: null,
  touch: {
    axes: { x: 0, y: 0, z: 0, yaw: 0, pitch: 0, zoom: 0, view_azimuth: 0, view_elevation: 0 },
    deadman: false, estop: false,
  },
  estopHeld: false, units: null, corrections: [], lastRevision: null, lastChange: -1e9,
  lastMode: null, stopAskedAt: -1e9,
  sender: null, reconnect: null, backoff: 500, ended: false, badFrames: 0, recordingFile: null,
  shown: {}, announced: null, plotsDirty: false, ticket: null, display: null, memoryKey: null,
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

const link = new InputLink();
const cameraVideo = new CameraVideo({
  video: $("camera-video"), rightVideo: $("camera-video-right"), eyes: $("camera-eyes"),
  stereoMode: $("stereo-mode"), frame: $("camera-frame"), notice: $("camera-notice"),
  toggle: $("camera-view-toggle"), overlayCanvas: $("camera-overlay"),
  onFigures: (text) => show("st-video", text),
  onNotice: (text) => { $("announcer").textContent = text; },
  onChannel: (channel, peer) => link.useChannel(channel, peer),
});

/** A REST call; never throws: a network failure answers {ok: false, status: 0}. */
async function api(method, path, body) {
  let response;
  try {
    response = await fetch(path, {
      method, headers: body ? { "content-type": "application/json" } : {},
      body: body ? JSON.stringify(body) : undefined, credentials: "same-origin",
    });
  } catch (error) {
    return { ok: false, status: 0, data: { detail: `the service is unreachable (${error.message})` } };
  }
  let data = null;
  try { data = await response.json(); } catch { data = null; }
  return { ok: response.ok, status: response.status, data };
}

/** What went wrong with a REST answer, in words. */
function failure(answer) {
  return (answer.data && typeof answer.data.detail === "string" && answer.data.detail)
    || `HTTP ${answer.status}`;
}

/** Show an error in the page's alert line (announced at once). */
function showError(text) {
  $("error").textContent = `${new Date().toLocaleTimeString()} ${text}`;
  $("error").hidden = false;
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
  if (login.ok && login.data && login.data.logged_in) return startConsole(login.data.operator);
  showLogin(login.status === 0 ? failure(login) : "");
}

/** Back to the login form, with ``message`` (why) under it. */
function showLogin(message) {
  $("login-view").hidden = false;
  $("console-view").hidden = true;
  $("login-error").textContent = message;
}

$("login-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const answer = await api("POST", "/api/login", {
    name: $("login-name").value, password: $("login-password").value,
  });
  if (!answer.ok) {
    $("login-error").textContent = `login failed: ${failure(answer)}`;
    return;
  }
  $("login-error").textContent = "";
  startConsole({ name: answer.data.operator, role: answer.data.role });
});

$("logout").addEventListener("click", async () => {
  const answer = await api("POST", "/api/logout");
  if (!answer.ok) { showError(`logout failed: ${failure(answer)}`); return; }
  endConsole("You logged out.");
});

/** Stop the console (input, views, reconnects) and go back to the login form. */
function endConsole(message) {
  state.ended = true;
  if (state.sender) { clearInterval(state.sender); state.sender = null; }
  if (state.reconnect) { clearTimeout(state.reconnect); state.reconnect = null; }
  const ws = state.ws;
  state.ws = null;
  if (ws) ws.close();
  cameraVideo.stop();
  showViews(false);
  $("st-connection").textContent = "offline";
  showLogin(message);
}

// -- console -----------------------------------------------------------------------------
async function startConsole(me) {
  state.ended = false;
  $("login-view").hidden = true;
  $("console-view").hidden = false;
  $("login-error").textContent = "";
  show("st-operator", me.name);
  const tools = await api("GET", "/api/tools");
  if (!tools.ok) showError(`cannot read the tools: ${failure(tools)}`);
  const select = $("tool-select");
  select.replaceChildren(...(Array.isArray(tools.data) ? tools.data : [])
    .map((t) => new Option(t.label, t.name)));
  const session = await api("GET", "/api/session");
  if (session.ok && session.data) select.value = session.data.tool;
  else showError(`cannot read the session: ${failure(session)}`);
  const toggle = $("show-3d");
  toggle.checked = new URLSearchParams(location.search).get("views") !== "off"
    && localStorage.getItem("show-3d") !== "off";
  showViews(toggle.checked);
  state.backoff = RECONNECT_FIRST_MS;
  connect();
  if (!state.sender) state.sender = setInterval(sendInput, SEND_PERIOD_MS);
  if (!state.display) state.display = setInterval(refreshDisplay, DISPLAY_PERIOD_MS);
  refreshRecordings();
  cameraVideo.start();
}

// Reconnects wait 0.5 s, then twice as long each time up to 10 s, with some jitter so
// that consoles do not all come back at once; a connection that opens starts afresh.
const RECONNECT_FIRST_MS = 500;
const RECONNECT_MAX_MS = 10000;
const SESSION_ENDED = 1008; // the service's close code when the session is gone
const TOO_MANY_CONNECTIONS = 4429; // this account has LCP_MAX_SOCKETS_PER_OPERATOR consoles open

function connect() {
  state.reconnect = null;
  if (state.ended) return;
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  const ws = new WebSocket(`${scheme}//${location.host}/ws`);
  state.ws = ws;
  ws.onopen = () => {
    $("st-connection").textContent = "connected";
    state.backoff = RECONNECT_FIRST_MS;
    link.useSocket(ws);
  };
  ws.onclose = (event) => {
    if (state.ws !== ws) return;
    $("st-connection").textContent = "offline";
    if (event.code === SESSION_ENDED) {
      endConsole(`Your session ended${event.reason ? ` (${event.reason})` : ""}: log in again.`);
      return;
    }
    if (event.code === TOO_MANY_CONNECTIONS) {
      // Another console of this account must close first: say so, and retry slowly.
      notice(`refused: ${event.reason || "too many consoles open for this account"}`);
      state.backoff = RECONNECT_MAX_MS;
    }
    const delay = state.backoff * (0.8 + 0.4 * Math.random());
    state.backoff = Math.min(RECONNECT_MAX_MS, state.backoff * 2);
    $("st-connection").textContent = `offline, retrying in ${(delay / 1000).toFixed(1)} s`;
    state.reconnect = setTimeout(connect, delay);
  };
  ws.onmessage = (event) => {
    let message;
    try {
      message = JSON.parse(event.data);
    } catch {
      state.badFrames += 1;
      if (state.badFrames === 1 || state.badFrames % 100 === 0) {
        notice(`ignored ${state.badFrames} unreadable message(s) from the service`);
      }
      return;
    }
    try {
      if (message.type === "state") onState(message);
      else if (message.type === "ack") link.onAck(message);
      else if (message.type === "input_channel") link.onBound(message);
      else if (message.type === "control") notice(message.message);
      else if (message.type === "error") notice(`refused: ${message.message}`);
    } catch (error) {
      state.badFrames += 1;
      if (state.badFrames === 1 || state.badFrames % 100 === 0) {
        notice(`ignored a malformed ${message && message.type} message (${error.message})`);
      }
    }
  };
}

function currentInput() {
  const pad = firstGamepad();
  if ($("gamepad-prompt").hidden !== !!pad) $("gamepad-prompt").hidden = !!pad;
  return combine(pad ? readGamepad(pad) : null, readKeyboard(state.keys), state.touch);
}

function sendInput() {
  const input = currentInput();
  show("st-deadman", input.deadman ? "held" : "released");
  const ws = state.ws;
  if (!ws || ws.readyState !== WebSocket.OPEN) return;
  if (input.estop && !state.estopHeld) { // pad B
    state.stopAskedAt = performance.now();
    link.send({ type: "estop" }); // by both paths: the first to arrive stops the robots
  }
  state.estopHeld = input.estop;
  const seq = state.seq++;
  const message = { type: "input", seq, axes: input.axes, deadman: input.deadman };
  const videoAge = cameraVideo.frameAgeMs(); // with a camera: no motion without its video
  if (videoAge !== null) message.video_age_ms = Math.min(Math.round(videoAge), 3600000);
  link.send(message);
}

/** Set an element's text only when it changes (the bar is fed 50 times a second). */
function show(id, text) {
  if (state.shown[id] === text) return;
  state.shown[id] = text;
  $(id).textContent = text;
}

/** Set a property only when it changes (the same value set again may still restyle). */
function setOnce(element, property, value) {
  if (element[property] !== value) element[property] = value;
}

/**
 * A state from the service (50 a second). What the operator must see at once (the mode,
 * a halt and its reason, who has control) is shown here; the rest of the bar and the
 * plots are redrawn by refreshDisplay at DISPLAY_PERIOD_MS: every change of the page is
 * painted and composited, in software when there is no GPU, on the CPU the input loop
 * and the 3D views need.
 */
function onState(s) {
  cameraVideo.overlay(s);
  link.onState(s);
  show("st-mode", s.holding ? "holding" : s.mode); // a hold resumes when input returns
  setOnce($("st-mode"), "className", `mode-${s.mode}`);
  const halt = s.halt_reason ? `Halted: ${s.halt_reason}` : "";
  show("halt-reason", halt);
  // Only a change of mode or halt reason is announced (role="status"), never the bar.
  const announcement = s.mode === "running" ? "Running" : `${s.mode === "estop" ? "E-stop" : "Halted"}`
    + (s.halt_reason ? `: ${s.halt_reason}` : "");
  if (announcement !== state.announced) {
    state.announced = announcement;
    $("announcer").textContent = announcement;
  }
  // A stop the operator did not ask for stays in the notices (a stale-input halt is shown
  // for one state only before the reason turns to "release and press the deadman"). Not
  // a released deadman, nor a stop this page asked for (e-stop, release of control).
  const asked = performance.now() - state.stopAskedAt < STOP_ASKED_MS;
  // A hold is counted in the bar's line figures, not noticed one by one.
  if (state.lastMode === "running" && s.mode !== "running" && s.halt_reason !== "deadman released"
      && !asked && !s.holding) {
    notice(`${s.mode === "estop" ? "e-stop" : "halted"}: ${s.halt_reason}`);
  }
  state.lastMode = s.holding ? "running" : s.mode; // a hold that ends in a halt is noticed
  show("st-control", `${s.controller ? "you" : s.controller_name || "nobody"} · ${s.observers} observing`);
  setOnce($("take-control"), "disabled", s.controller);
  setOnce($("release-control"), "disabled", !s.controller);
  if (document.activeElement !== $("tool-select")) setOnce($("tool-select"), "value", s.tool);
  // Another operator, tool or start of the memory (a warm start, a reset) is no learning.
  const memoryKey = `${s.operator}/${s.tool}/${JSON.stringify(s.memory.origin ?? null)}`;
  const sameMemory = memoryKey === state.memoryKey;
  state.memoryKey = memoryKey;
  if (sameMemory && state.units !== null && s.memory.units > state.units) {
    notice(`the memory added a unit (${s.memory.units} now)`);
  }
  state.units = s.memory.units;
  zoomPlot.add(s.time, [s.zoom.actual, s.zoom.commanded, s.zoom.nominal]);
  // A correction is a run of memory revisions with no pause of 1 s or more inside it.
  if (sameMemory && state.lastRevision !== null && s.memory.revision > state.lastRevision) {
    if (s.time - state.lastChange >= 1.0) state.corrections.push(s.time);
    state.lastChange = s.time;
  }
  state.lastRevision = s.memory.revision;
  while (state.corrections.length && state.corrections[0] < s.time - 60) state.corrections.shift();
  correctionsPlot.add(s.time, [state.corrections.length]);
  // A recording that ended (or began) shows in the list.
  const recording = s.recording ? s.recording.file : null;
  if (recording !== state.recordingFile) {
    state.recordingFile = recording;
    refreshRecordings();
  }
  state.last = s; // only a state read whole so far: refreshDisplay reads it later
  state.plotsDirty = true;
}

const RECORDINGS_SHOWN = 10;

/** The newest recordings this operator may download, each a link to its MCAP file. */
async function refreshRecordings() {
  const answer = await api("GET", "/api/recordings");
  const list = $("recordings");
  if (!answer.ok || !Array.isArray(answer.data)) {
    list.replaceChildren();
    return;
  }
  const items = answer.data.slice(-RECORDINGS_SHOWN).reverse().map((r) => {
    const item = document.createElement("li");
    const when = r.start ? new Date(r.start).toLocaleString() : r.id;
    const label = `${when} · ${r.operator} · ${r.tool} · ${(r.bytes / 1e6).toFixed(1)} MB`;
    if (r.finished) {
      const link = document.createElement("a");
      link.href = `/api/recordings/${encodeURIComponent(r.id)}`;
      link.download = `${r.id}.mcap`;
      link.textContent = label;
      item.append(link);
      if (r.video_bytes) { // the session's camera video, a second file for Foxglove
        const video = document.createElement("a");
        video.href = `/api/recordings/${encodeURIComponent(r.id)}/video`;
        video.download = `${r.id}-video.mcap`;
        video.textContent = `video ${(r.video_bytes / 1e6).toFixed(1)} MB`;
        item.append(" · ", video);
      }
    } else {
      item.textContent = `${label} (recording)`;
    }
    return item;
  });
  list.replaceChildren(...items);
}

/** Where the memory in use started, in words. */
function memoryOrigin(memory) {
  const from = memory.origin
    ? `started from the population (revision ${memory.origin.population}, `
      + `${memory.origin.operators} operator${memory.origin.operators === 1 ? "" : "s"})`
    : "started empty";
  return `${memory.units} units, ${from}`;
}

/** Start the operator's memory for the mounted tool again: from the population or empty. */
async function resetMemory(to) {
  const s = state.last;
  if (!s) return;
  if (!s.controller) { // the memory in the state is the one in control's
    showError("take control first: the memory shown is the operator's in control");
    return;
  }
  const words = to === "population" ? "start again from the population's" : "forget";
  if (!window.confirm(`${words} your memory for ${s.tool}?`)) return;
  const path = `/api/preferences/${encodeURIComponent(s.operator)}/${encodeURIComponent(s.tool)}/reset`;
  const answer = await api("POST", path, { to });
  if (answer.ok) notice(`memory for ${s.tool}: ${to === "population" ? "from the population" : "empty"}`);
  else showError(`could not reset the memory: ${failure(answer)}`);
}

const STOP_ASKED_MS = 2000; // a stop within this of the page asking for one was asked for
const DISPLAY_PERIOD_MS = 250; // the bar's figures and the plots: 4 times a second

/** The bar's figures from the latest state, and the plots (see onState). */
function refreshDisplay() {
  showLink();
  const s = state.last;
  if (!s || !state.plotsDirty) return;
  try {
    showFigures(s);
  } catch (error) { // a state that lacks a figure: shown as ignored, never a dead timer
    state.last = null;
    state.badFrames += 1;
    if (state.badFrames === 1 || state.badFrames % 100 === 0) {
      notice(`ignored a malformed state message (${error.message})`);
    }
  }
}

/** The line's figures in the bar, and a notice when it turns too poor to drive well. */
function showLink() {
  const f = link.figures();
  if (f.rttMs !== null) show("st-rtt", `${f.rttMs.toFixed(0)} ms`);
  const loss = f.loss === null ? "–" : `${(100 * f.loss).toFixed(1)} %`;
  const channel = f.channel ? `channel${f.channelLoss === null ? "" : ` ${(100 * f.channelLoss).toFixed(1)} % lost`}`
    : "websocket only";
  show("st-line", `jitter ${f.jitterMs.toFixed(0)} ms · lost ${loss} · ${f.holdsPerMinute.toFixed(0)} holds/min · ${channel}`);
  setOnce($("st-line"), "className", f.poor ? "line-poor" : "");
  if (f.poor && state.linkWarned === null) {
    notice(`the line is poor (${f.poor}): the robots may hold, or halt`);
  }
  state.linkWarned = f.poor;
}

/** The bar's figures and the plots from one state. */
function showFigures(s) {
  show("st-input-age", s.input_age_ms === null ? "–" : `${s.input_age_ms.toFixed(0)} ms`);
  show("st-late", String(s.late_ticks));
  show("st-operator", s.operator);
  show("st-tool", s.tool);
  show("st-zoom", `${s.zoom.actual.toFixed(3)} m`);
  show("st-learned", `${s.zoom.commanded.toFixed(3)} m (${s.zoom.learned_offset >= 0 ? "+" : ""}`
    + `${s.zoom.learned_offset.toFixed(3)})`);
  show("st-units", String(s.memory.units));
  show("memory-origin", memoryOrigin(s.memory));
  if (s.viewpoint) {
    const [az, el] = s.viewpoint.commanded, [laz, lel] = s.viewpoint.learned;
    show("st-view", `${az.toFixed(1)}° / ${el.toFixed(1)}° (learned ${laz.toFixed(1)}° / `
      + `${lel.toFixed(1)}°)`);
  }
  if (s.visibility) {
    const sight = s.visibility.visible ? "yes" : `no (${s.visibility.blockers.join(", ") || "out of view"})`;
    show("st-visible", `${sight} · ${(100 * s.visibility.share_last_minute).toFixed(1)} % last min`);
  }
  for (const robot of ["fr", "gr"]) {
    const link = s.links && s.links[robot];
    if (!link) continue;
    show(`st-link-${robot}`, link.driver === "sim" ? "simulated"
      : link.connected ? `RSI ${link.cycle_ms === null ? "–" : link.cycle_ms.toFixed(1)} ms, `
        + `${link.late_answers} late, delay ${link.robot_delay}` : "RSI down");
  }
  const rec = s.recording;
  show("st-recording", !rec ? "off" : rec.error ? `stopped (${rec.error})`
    : rec.file ? `${(rec.bytes / 1e6).toFixed(1)} MB${rec.dropped ? `, ${rec.dropped} dropped` : ""}`
      : "idle");
  zoomPlot.draw();
  correctionsPlot.draw();
  state.plotsDirty = false;
}

// The 3D views load from the other name of the loopback address (localhost for
// 127.0.0.1 and back): another site, so Chromium renders them in a process of their own
// and their WebGL never blocks this page's input loop. Cookies do not cross sites: the
// service gives the frames a ticket of this session in their path. Under any other host
// name the views stay on this origin (same process), with the software cap below.
// On software rendering (no usable GPU) they are capped to SOFTWARE_MAX_FPS, a quarter
// of the pixel ratio and no multisampling (static/scene-frame.js), which keeps the CPU
// for the rest; the console says so once. Measured in docs/performance.md ("Console
// with 3D views on software rendering").
const SOFTWARE_MAX_FPS = 12;
const SOFTWARE_DPR = 0.25; // the views' pixels per CSS pixel, in each direction
const SOFTWARE_RENDERERS = ["swiftshader", "llvmpipe", "softpipe", "software"];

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
const renderer = webglRenderer();

const SIBLING_HOSTS = { "127.0.0.1": "localhost", localhost: "127.0.0.1" };

/** Where the 3D views load from: this service under its other loopback name, if any. */
function sceneOrigin() {
  const sibling = SIBLING_HOSTS[location.hostname];
  return sibling ? `${location.protocol}//${sibling}${location.port ? `:${location.port}` : ""}` : "";
}

async function showViews(on) {
  document.querySelector(".views").classList.toggle("off", !on);
  $("render-note").hidden = !(on && renderer.software);
  if (!on) {
    $("scene-frame").src = "about:blank";
    $("camera-frame").src = "about:blank";
    return;
  }
  const ticket = await api("POST", "/scene/tickets");
  if (!ticket.ok || !ticket.data) {
    showError(`the 3D views are unavailable: ${failure(ticket)}`);
    return;
  }
  const query = renderer.software ? `?lcpMaxFps=${SOFTWARE_MAX_FPS}&fixedDpr=${SOFTWARE_DPR}` : "";
  $("scene-frame").src = sceneOrigin() + ticket.data.cell + query;
  $("camera-frame").src = sceneOrigin() + ticket.data.camera + query;
}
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
$("show-3d").addEventListener("change", (event) => {
  localStorage.setItem("show-3d", event.target.checked ? "on" : "off");
  showViews(event.target.checked);
});

// -- buttons -----------------------------------------------------------------------------
function sendMessage(message) {
  return link.send(message); // an e-stop by both paths
}

async function estop() {
  state.stopAskedAt = performance.now();
  if (sendMessage({ type: "estop" })) return;
  const answer = await api("POST", "/api/estop");
  if (!answer.ok) {
    showError(`E-STOP NOT SENT: ${failure(answer)}. Use the cell's wired e-stop.`);
  } else {
    notice("e-stop latched (sent over REST)");
  }
}
$("estop").addEventListener("click", estop);
$("estop-reset").addEventListener("click", async () => {
  const answer = await api("POST", "/api/estop/reset");
  if (answer.ok) notice("e-stop reset: release and press the deadman to resume");
  else showError(`e-stop not reset: ${failure(answer)}`);
});
$("take-control").addEventListener("click", () => sendMessage({ type: "take_control" }));
$("memory-reset-population").addEventListener("click", () => resetMemory("population"));
$("memory-reset-empty").addEventListener("click", () => resetMemory("empty"));
$("release-control").addEventListener("click", () => {
  state.stopAskedAt = performance.now();
  sendMessage({ type: "release_control" });
});
$("tool-select").addEventListener("change", async (event) => {
  const answer = await api("PUT", "/api/session", { tool: event.target.value });
  if (!answer.ok) {
    showError(`tool not changed: ${failure(answer)}`);
    if (state.last) event.target.value = state.last.tool;
  }
});

// -- keyboard and touch ------------------------------------------------------------------
const KEYS = new Set(["KeyW", "KeyA", "KeyS", "KeyD", "KeyQ", "KeyE", "KeyJ", "KeyL", "KeyI", "KeyK",
  "KeyU", "KeyO", "ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "ShiftLeft", "ShiftRight",
  "Space"]);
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

const deadman = $("touch-deadman");
holdable(deadman, (on) => { state.touch.deadman = on; deadman.classList.toggle("held", on); });
for (const button of document.querySelectorAll(".pad button")) {
  const axis = button.dataset.axis, value = Number(button.dataset.value);
  holdable(button, (on) => {
    state.touch.axes[axis] = on ? value : 0;
    button.classList.toggle("held", on);
  });
}
window.addEventListener("gamepadconnected", (event) => notice(`gamepad connected: ${event.gamepad.id}`));
window.addEventListener("gamepaddisconnected", () => notice("gamepad disconnected"));

boot();
