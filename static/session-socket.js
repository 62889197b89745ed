// The console's websocket to the service (/ws): connect, reconnect with backoff, dispatch
// the service's messages, and send the operator's input every SEND_PERIOD_MS.

import { show, $ } from "/static/dom.js";
import { ignored, notice } from "/static/notices.js";

const SEND_PERIOD_MS = 20; // [ms] the input is sent at 50 Hz, heartbeats included
// Reconnects wait 0.5 s, then twice as long each time up to 10 s, with some jitter so
// that consoles do not all come back at once; a connection that opens starts afresh.
const RECONNECT_FIRST_MS = 500; // [ms]
const RECONNECT_MAX_MS = 10000; // [ms]
const RECONNECT_JITTER = 0.2; // each wait is off by up to ± this share of it, at random
const SESSION_ENDED = 1008; // the service's close code when the session is gone
const TOO_MANY_CONNECTIONS = 4429; // this account has LCP_MAX_SOCKETS_PER_OPERATOR consoles open
const VIDEO_AGE_MAX_MS = 3600000; // [ms] the largest video_age_ms the service takes (an hour)

/** The session's websocket and the 50 Hz input sender. */
export class SessionSocket {
  /**
   * @param {{link: import("/static/link.js").InputLink,
   *   sample: () => {axes: object, deadman: boolean, estop: boolean},
   *   videoAgeMs: () => number | null, onState: (state: object) => void,
   *   onStopAsked: () => void, onSessionEnded: (reason: string) => void}} parts
   *   ``sample``: the operator's input now; ``videoAgeMs``: [ms] since the camera video
   *   last showed a new frame (null: no camera video); ``onStopAsked``: the pad asked for
   *   an e-stop; ``onSessionEnded``: the service closed the socket for want of a session.
   */
  constructor(parts) {
    Object.assign(this, parts);
    this.ws = null;
    this.reconnect = null; // the timeout of the next connect
    this.backoffMs = RECONNECT_FIRST_MS; // [ms] the next reconnect's wait, before its jitter
    this.ended = false; // stopped: no reconnect
    this.sender = null; // the interval of sendInput
    this.seq = 0; // the next input message's
    this.estopHeld = false; // the e-stop of the input last sent was held
  }

  /** Connect, and send the input from now on (reconnecting until stop()). */
  start() {
    this.ended = false;
    this.backoffMs = RECONNECT_FIRST_MS;
    this.connect();
    if (!this.sender) this.sender = setInterval(() => this.sendInput(), SEND_PERIOD_MS);
  }

  /** Close the socket, stop sending and reconnecting. */
  stop() {
    this.ended = true;
    if (this.sender) { clearInterval(this.sender); this.sender = null; }
    if (this.reconnect) { clearTimeout(this.reconnect); this.reconnect = null; }
    const ws = this.ws;
    this.ws = null;
    if (ws) ws.close();
    $("st-connection").textContent = "offline";
  }

  connect() {
    this.reconnect = null;
    if (this.ended) return;
    const scheme = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${scheme}//${location.host}/ws`);
    this.ws = ws;
    ws.onopen = () => {
      $("st-connection").textContent = "connected";
      this.backoffMs = RECONNECT_FIRST_MS;
      this.link.useSocket(ws);
    };
    ws.onclose = (event) => {
      if (this.ws !== ws) return;
      $("st-connection").textContent = "offline";
      if (event.code === SESSION_ENDED) {
        this.onSessionEnded(event.reason);
        return;
      }
      if (event.code === TOO_MANY_CONNECTIONS) {
        // Another console of this account must close first: say so, and retry slowly.
        notice(`refused: ${event.reason || "too many consoles open for this account"}`);
        this.backoffMs = RECONNECT_MAX_MS;
      }
      const delay = this.backoffMs * (1 - RECONNECT_JITTER + 2 * RECONNECT_JITTER * Math.random());
      this.backoffMs = Math.min(RECONNECT_MAX_MS, this.backoffMs * 2);
      $("st-connection").textContent = `offline, retrying in ${(delay / 1000).toFixed(1)} s`;
      this.reconnect = setTimeout(() => this.connect(), delay);
    };
    ws.onmessage = (event) => this.onMessage(event.data);
  }

  /** A message from the service, by its type. */
  onMessage(data) {
    let message;
    try {
      message = JSON.parse(data);
    } catch {
      ignored((count) => `ignored ${count} unreadable message(s) from the service`);
      return;
    }
    try {
      if (message.type === "state") this.onState(message);
      else if (message.type === "ack") this.link.onAck(message);
      else if (message.type === "input_channel") this.link.onBound(message);
      else if (message.type === "control") notice(message.message);
      else if (message.type === "error") notice(`refused: ${message.message}`);
    } catch (error) {
      ignored(() => `ignored a malformed ${message && message.type} message (${error.message})`);
    }
  }

  /** The input now (every SEND_PERIOD_MS): its deadman in the bar, and sent when connected. */
  sendInput() {
    const input = this.sample();
    show("st-deadman", input.deadman ? "held" : "released");
    const ws = this.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN) return;
    if (input.estop && !this.estopHeld) { // pad B
      this.onStopAsked();
      this.link.send({ type: "estop" }); // by both paths: the first to arrive stops the robots
    }
    this.estopHeld = input.estop;
    const seq = this.seq++;
    const message = { type: "input", seq, axes: input.axes, deadman: input.deadman };
    const videoAge = this.videoAgeMs(); // with a camera: no motion without its video
    if (videoAge !== null) message.video_age_ms = Math.min(Math.round(videoAge), VIDEO_AGE_MAX_MS);
    this.link.send(message);
  }
}
