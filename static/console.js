// The operator console's entry: login and logout, and the parts of a session wired
// together: the websocket and its 50 Hz input (session-socket.js), the input's two paths
// (link.js), the controls (controls.js), the status bar (status-bar.js), the memory
// (memory-panel.js), who teaches the population (population-panel.js, an admin's), the
// recordings (recordings.js), the 3D views (scene-views.js) and the camera video
// (video.js). Every notice, alert and announcement goes through notices.js (the login
// form keeps its own error line).
import { $, show } from "/static/dom.js";
import { api, failure } from "/static/rest.js";
import { ignored, notice } from "/static/notices.js";
import { InputLink } from "/static/link.js";
import { CameraVideo } from "/static/video.js";
import { SessionSocket } from "/static/session-socket.js";
import { Controls } from "/static/controls.js";
import { StatusBar } from "/static/status-bar.js";
import { MemoryPanel } from "/static/memory-panel.js";
import { PopulationPanel } from "/static/population-panel.js";
import { Recordings } from "/static/recordings.js";
import { SceneViews } from "/static/scene-views.js";

const DISPLAY_PERIOD_MS = 250; // [ms] the bar's figures and the plots: 4 times a second

const link = new InputLink();
const cameraVideo = new CameraVideo({
  video: $("camera-video"), rightVideo: $("camera-video-right"), eyes: $("camera-eyes"),
  stereoMode: $("stereo-mode"), frame: $("camera-frame"), notice: $("camera-notice"),
  toggle: $("camera-view-toggle"), overlayCanvas: $("camera-overlay"),
  onFigures: (text) => show("st-video", text),
  onNotice: (text) => notice(text, "status"),
  onChannel: (channel, peer) => link.useChannel(channel, peer),
});
const statusBar = new StatusBar(link);
const memoryPanel = new MemoryPanel();
const populationPanel = new PopulationPanel();
const recordings = new Recordings();
const views = new SceneViews();
const controls = new Controls({ link, onStopAsked: () => statusBar.stopAsked() });
const socket = new SessionSocket({
  link,
  sample: () => controls.sample(),
  videoAgeMs: () => cameraVideo.frameAgeMs(),
  onState,
  onStopAsked: () => statusBar.stopAsked(),
  onSessionEnded: (reason) => endConsole(`Your session ended${reason ? ` (${reason})` : ""}: log in again.`),
});

let ended = false; // the console ended (a logout, the session's end) since it last started
let display = null; // the interval of refreshDisplay
let undrawn = null; // the newest state read whole, until refreshDisplay draws it

/** A state from the service (50 a second), to each part; the figures wait for refreshDisplay. */
function onState(s) {
  cameraVideo.overlay(s);
  link.onState(s);
  statusBar.onState(s);
  controls.onState(s);
  memoryPanel.onState(s);
  recordings.onState(s);
  undrawn = s; // only a state read whole so far
}

/** The line's figures; the bar's figures and the plots of the newest state (see onState). */
function refreshDisplay() {
  statusBar.showLine();
  const s = undrawn;
  if (!s) return;
  undrawn = null;
  try {
    statusBar.showFigures(s);
    memoryPanel.draw(s);
  } catch (error) { // a state that lacks a figure: shown as ignored, never a dead timer
    ignored(() => `ignored a malformed state message (${error.message})`);
  }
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
  if (!answer.ok) { notice(`logout failed: ${failure(answer)}`, "alert"); return; }
  endConsole("You logged out.");
});

// -- console -----------------------------------------------------------------------------
async function startConsole(me) {
  ended = false;
  $("login-view").hidden = true;
  $("console-view").hidden = false;
  $("login-error").textContent = "";
  show("st-operator", me.name);
  await controls.loadTools();
  views.start();
  if (!ended) socket.start(); // not after a logout while the tools were read
  if (!display) display = setInterval(refreshDisplay, DISPLAY_PERIOD_MS);
  recordings.refresh();
  if (!ended) populationPanel.start(me); // an admin's, and not after a logout either
  cameraVideo.start();
}

/** Stop the console (input, views, reconnects) and go back to the login form. */
function endConsole(message) {
  ended = true;
  socket.stop();
  cameraVideo.stop();
  populationPanel.stop();
  views.show(false);
  showLogin(message);
}

boot();
