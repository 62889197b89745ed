// The console's input link: every input message (and an e-stop) goes on the websocket
// and, once the WebRTC peer is up, on its unordered, unretransmitted "input" data channel
// too, so that a datagram lost on a poor line costs one sample and never holds the ones
// behind it, as the websocket's TCP does. The service applies whichever copy comes first.
// And the figures of the line the operator drives over: round trip, jitter, input lost,
// holds a minute, with a warning before the line is too poor to drive.

const WINDOW_MS = 10000; // the loss and the holds are counted over this long (and per minute)
const SENT_KEPT = 500; // send times kept for the round trips (10 s at 50 Hz)
// Past any of these the console warns: the robots would hold often, or halt.
export const POOR = { rttMs: 150, jitterMs: 40, loss: 0.05, holdsPerMinute: 4 };

/** The input's two paths and the figures of the line. */
export class InputLink {
  constructor() {
    this.ws = null;
    this.channel = null;
    this.peer = null; // the WebRTC peer's id, from the service's answer
    this.bound = false; // the service said the channel feeds this websocket's connection
    this.sent = new Map(); // seq → [ms] performance.now() when it was sent
    this.acked = new Set(); // seqs acked already (the second path's ack is no round trip)
    this.rttMs = null; // the newest round trip, input sent → its ack (by the quicker path)
    this.jitterMs = 0; // the mean change between round trips (RFC 3550's estimator)
    this.acks = []; // [ms, seq, received, channel_received] of each ack, over WINDOW_MS
    this.holds = []; // [ms, holds] of the states, over WINDOW_MS
  }

  /** A websocket opened: the channel, if there is one, is bound to its connection. */
  useSocket(ws) {
    this.ws = ws;
    this.bound = false;
    this.bind();
  }

  /** The peer's input channel opened (``peer``: the peer's id). */
  useChannel(channel, peer) {
    this.channel = channel;
    this.peer = peer;
    this.bound = false;
    channel.onmessage = (event) => {
      let message = null;
      try { message = JSON.parse(event.data); } catch { return; }
      if (message && message.type === "ack") this.onAck(message);
    };
    channel.onclose = () => {
      if (this.channel !== channel) return;
      this.channel = null;
      this.bound = false;
    };
    this.bind();
  }

  bind() {
    if (this.ws && this.ws.readyState === WebSocket.OPEN && this.channel
        && this.channel.readyState === "open") {
      this.ws.send(JSON.stringify({ type: "input_channel", peer: this.peer }));
    }
  }

  /** The service bound the channel (its ``input_channel`` message). */
  onBound(message) {
    this.bound = message.peer === this.peer;
  }

  /** Send a message by both paths; false if the websocket is not open. */
  send(message) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    const text = JSON.stringify(message);
    if (message.type === "input") {
      this.sent.set(message.seq, performance.now());
      if (this.sent.size > SENT_KEPT) this.sent.delete(this.sent.keys().next().value);
    }
    this.ws.send(text);
    if (this.bound && this.channel && this.channel.readyState === "open") {
      try { this.channel.send(text); } catch { /* closing: the websocket carries it */ }
    }
    return true;
  }

  /** An ack, by either path: the round trip of its input (the first ack of it only). */
  onAck(message) {
    const now = performance.now();
    if (this.acked.has(message.seq)) return;
    this.acked.add(message.seq);
    if (this.acked.size > SENT_KEPT) this.acked.delete(this.acked.values().next().value);
    const sentAt = this.sent.get(message.seq);
    if (sentAt !== undefined) {
      const rtt = now - sentAt;
      if (this.rttMs !== null) this.jitterMs += (Math.abs(rtt - this.rttMs) - this.jitterMs) / 16;
      this.rttMs = rtt;
    }
    if (typeof message.received === "number") {
      this.acks.push([now, message.seq, message.received, message.channel_received]);
      while (this.acks.length && this.acks[0][0] < now - WINDOW_MS) this.acks.shift();
    }
  }

  /** A state: its count of holds. */
  onState(s) {
    if (typeof s.holds !== "number") return;
    const now = performance.now();
    this.holds.push([now, s.holds]);
    while (this.holds.length > 1 && this.holds[0][0] < now - WINDOW_MS) this.holds.shift();
  }

  /**
   * The line's figures: round trip and jitter [ms], the share of input lost (by both
   * paths) and lost on the channel (null: no channel), holds a minute, and whether the
   * line is too poor to drive well (the first figure past POOR, or null).
   */
  figures() {
    let loss = null;
    let channelLoss = null;
    if (this.acks.length >= 2) {
      const first = this.acks.reduce((a, b) => (b[1] < a[1] ? b : a));
      const last = this.acks.reduce((a, b) => (b[1] > a[1] ? b : a));
      const sent = last[1] - first[1];
      if (sent >= 25) { // half a second of input at least
        loss = clampShare(1 - (last[2] - first[2]) / sent);
        if (this.bound) channelLoss = clampShare(1 - (last[3] - first[3]) / sent);
      }
    }
    let holdsPerMinute = 0;
    if (this.holds.length >= 2) {
      const [t0, h0] = this.holds[0];
      const [t1, h1] = this.holds[this.holds.length - 1];
      holdsPerMinute = (h1 - h0) * 60000 / Math.max(t1 - t0, WINDOW_MS);
    }
    let poor = null;
    if (this.rttMs !== null && this.rttMs > POOR.rttMs) poor = `round trip ${this.rttMs.toFixed(0)} ms`;
    else if (this.jitterMs > POOR.jitterMs) poor = `jitter ${this.jitterMs.toFixed(0)} ms`;
    else if (loss !== null && loss > POOR.loss) poor = `${(100 * loss).toFixed(0)} % of input lost`;
    else if (holdsPerMinute > POOR.holdsPerMinute) poor = `${holdsPerMinute.toFixed(0)} holds a minute`;
    return {
      rttMs: this.rttMs, jitterMs: this.jitterMs, loss, channelLoss, holdsPerMinute,
      channel: this.bound && Boolean(this.channel), poor,
    };
  }
}

function clampShare(value) {
  return Math.min(1, Math.max(0, value));
}
