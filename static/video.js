// The camera platform's live video in the console: WebRTC from the service (GET
// /api/video, POST /api/video/offer), shown in #camera-video over the rendered camera
// view, which stays one click away. Without a camera (LCP_CAMERA_SOURCE=none) nothing of
// this shows and the rendered view is the camera pane. With or without a camera, the peer
// carries the joystick's input channel ("input": unordered, no retransmits), handed to
// ``onChannel`` once open (static/link.js).

const STATUS_PERIOD_MS = 1000; // the camera's status is asked for every second
const GATHER_MAX_MS = 2000; // the offer goes with the ICE candidates gathered by then
const RETRY_FIRST_MS = 1000; // a failed or lost peer is negotiated again after this...
const RETRY_MAX_MS = 10000; // ...doubling up to this
const FPS_WINDOW_MS = 2000; // frames displayed over this long give the frame rate
const LAYOUT_PERIOD_MS = 250; // the notice and the figures are redrawn this often
const STALE_MS = 500; // no new frame for this long: "camera video lost" (15 frames at 30 fps)

/** The camera's video, its peer connection and its figures. */
export class CameraVideo {
  /**
   * @param {{video: HTMLVideoElement, rightVideo: HTMLVideoElement, eyes: HTMLElement,
   *   stereoMode: HTMLSelectElement, frame: HTMLElement, notice: HTMLElement,
   *   toggle: HTMLButtonElement, overlayCanvas: HTMLCanvasElement,
   *   onFigures: (text: string) => void, onNotice: (text: string) => void,
   *   onChannel: (channel: RTCDataChannel, peer: string) => void}} parts
   */
  constructor(parts) {
    Object.assign(this, parts);
    this.peer = null;
    this.status = null;
    this.running = false;
    this.preferVideo = localStorage.getItem("camera-view") !== "rendered";
    this.retryMs = RETRY_FIRST_MS;
    this.retry = null;
    this.poll = null;
    this.redraw = null;
    this.displayed = []; // [ms] performance.now() of each frame shown, over FPS_WINDOW_MS
    this.said = ""; // the notice last announced
    this.latencyMs = null; // the newest frame's capture → display, where the browser says
    this.lastShownAt = null; // [ms] performance.now() of the last frame displayed
    this.stereoMode.value = localStorage.getItem("stereo-mode") || "left";
    this.stereoMode.addEventListener("change", () => {
      localStorage.setItem("stereo-mode", this.stereoMode.value);
      this.layout();
    });
    this.toggle.addEventListener("click", () => {
      this.preferVideo = !this.preferVideo;
      localStorage.setItem("camera-view", this.preferVideo ? "video" : "rendered");
      this.layout();
    });
    this.watchFrames();
  }

  /** Start: ask for the camera's status, and negotiate if there is a camera. */
  async start() {
    this.running = true;
    await this.refresh();
    if (!this.poll) this.poll = setInterval(() => this.refresh(), STATUS_PERIOD_MS);
    if (!this.redraw) this.redraw = setInterval(() => this.layout(), LAYOUT_PERIOD_MS);
  }

  /** Stop (a logout): close the peer, stop asking. */
  stop() {
    this.running = false;
    clearInterval(this.poll);
    clearInterval(this.redraw);
    this.poll = null;
    this.redraw = null;
    clearTimeout(this.retry);
    this.retry = null;
    this.hangUp();
    this.status = null;
    this.layout();
  }

  /** [ms] since the video last showed a new frame (null: none yet). */
  frameAgeMs() {
    return this.lastShownAt === null ? null : performance.now() - this.lastShownAt;
  }

  async refresh() {
    let status = null;
    try {
      const answer = await fetch("/api/video", { credentials: "same-origin" });
      if (answer.ok) status = await answer.json();
    } catch { status = null; }
    if (!this.running) return;
    this.status = status;
    // The peer is made with or without a camera: it carries the input channel.
    if (status && !this.peer && !this.retry && "RTCPeerConnection" in window) this.negotiate();
    this.layout();
  }

  async negotiate() {
    const peer = new RTCPeerConnection({ iceServers: this.status.ice_servers });
    this.peer = peer;
    // The left eye (or the one camera) on the first transceiver, the right eye on the second.
    const eyes = [];
    if (this.status.configured) eyes.push(peer.addTransceiver("video", { direction: "recvonly" }));
    if (this.status.configured && this.status.stereo) {
      eyes.push(peer.addTransceiver("video", { direction: "recvonly" }));
    }
    // A lost input is never sent again: the next one, 20 ms later, is newer.
    const channel = peer.createDataChannel("input", { ordered: false, maxRetransmits: 0 });
    let peerId = null;
    channel.onopen = () => { if (peer === this.peer && peerId) this.onChannel(channel, peerId); };
    peer.ontrack = (event) => {
      const element = event.transceiver === eyes[1] ? this.rightVideo : this.video;
      element.srcObject = new MediaStream([event.track]);
      element.play().catch(() => {}); // muted: autoplay is allowed
    };
    peer.onconnectionstatechange = () => {
      if (peer !== this.peer) return;
      console.info(`camera video: peer ${peer.connectionState}`);
      if (peer.connectionState === "connected") this.retryMs = RETRY_FIRST_MS;
      if (["failed", "closed", "disconnected"].includes(peer.connectionState)) this.again();
    };
    try {
      await peer.setLocalDescription(await peer.createOffer());
      await gathered(peer, GATHER_MAX_MS);
      const answer = await fetch("/api/video/offer", {
        method: "POST", credentials: "same-origin", headers: { "content-type": "application/json" },
        body: JSON.stringify({ type: "offer", sdp: peer.localDescription.sdp }),
      });
      if (!answer.ok) throw new Error(`HTTP ${answer.status}`);
      const { type, sdp, peer: id } = await answer.json();
      if (peer !== this.peer) return;
      peerId = id;
      await peer.setRemoteDescription({ type, sdp });
      if (channel.readyState === "open") this.onChannel(channel, peerId);
    } catch {
      if (peer === this.peer) this.again();
    }
  }

  /** Negotiate afresh after a back-off (a failed, closed or refused peer). */
  again() {
    this.hangUp();
    if (!this.running || this.retry) return;
    this.retry = setTimeout(() => { this.retry = null; this.refresh(); }, this.retryMs);
    this.retryMs = Math.min(2 * this.retryMs, RETRY_MAX_MS);
  }

  hangUp() {
    if (this.peer) { this.peer.onconnectionstatechange = null; this.peer.close(); }
    this.peer = null;
    this.video.srcObject = null;
    this.rightVideo.srcObject = null;
  }

  /** Count the frames the video shows, and their latency where the browser knows it. */
  watchFrames() {
    if (!("requestVideoFrameCallback" in HTMLVideoElement.prototype)) return;
    const onFrame = (now, metadata) => {
      this.lastShownAt = performance.now();
      this.displayed.push(this.lastShownAt);
      // A remote WebRTC frame's capture time, mapped to this clock through the sender's
      // RTCP reports (the service stamps it as it sends: the encoding is in, not the camera).
      this.latencyMs = typeof metadata.captureTime === "number"
        ? metadata.expectedDisplayTime - metadata.captureTime : null;
      this.video.requestVideoFrameCallback(onFrame);
    };
    this.video.requestVideoFrameCallback(onFrame);
  }

  /**
   * Draw the overlay over the video from a state: the tool point where the calibrated
   * camera sees it (state.camera.tool_pixel), the zoom distance (actual and learned) and
   * the line of sight.
   */
  overlay(s) {
    this.overlayState = s; // drawn at the next display refresh, however often states come
    if (this.overlayPending) return;
    this.overlayPending = true;
    requestAnimationFrame(() => { this.overlayPending = false; this.drawOverlay(this.overlayState); });
  }

  drawOverlay(s) {
    const canvas = this.overlayCanvas;
    const shown = !this.video.hidden && !this.eyes.classList.contains("inset") && s && s.camera
      && (this.eyes.classList.contains("eyes-left") || this.eyes.classList.contains("eyes-anaglyph"));
    canvas.hidden = !shown;
    if (!shown) return;
    const box = this.video.getBoundingClientRect();
    const pane = canvas.parentElement.getBoundingClientRect(); // the pane the canvas sits in
    // The picture inside the element (object-fit: contain keeps the camera's aspect).
    const scale = Math.min(box.width / s.camera.width, box.height / s.camera.height);
    const width = s.camera.width * scale, height = s.camera.height * scale;
    const left = box.left - pane.left + (box.width - width) / 2;
    const top = box.top - pane.top + (box.height - height) / 2;
    Object.assign(canvas.style, { left: `${left}px`, top: `${top}px`, width: `${width}px`, height: `${height}px` });
    const ratio = window.devicePixelRatio || 1;
    if (canvas.width !== Math.round(width * ratio)) canvas.width = Math.round(width * ratio);
    if (canvas.height !== Math.round(height * ratio)) canvas.height = Math.round(height * ratio);
    const context = canvas.getContext("2d");
    context.setTransform(ratio, 0, 0, ratio, 0, 0);
    context.clearRect(0, 0, width, height);
    const visible = s.visibility && s.visibility.visible;
    if (s.camera.tool_pixel) {
      const [u, v] = s.camera.tool_pixel;
      context.strokeStyle = visible ? "#4fd18b" : "#ff6b6b";
      context.lineWidth = 2;
      context.beginPath();
      context.arc(u * scale, v * scale, 14, 0, 2 * Math.PI);
      context.moveTo(u * scale - 22, v * scale); context.lineTo(u * scale - 8, v * scale);
      context.moveTo(u * scale + 8, v * scale); context.lineTo(u * scale + 22, v * scale);
      context.stroke();
    }
    const learned = s.zoom.learned_offset * 100;
    const lines = [
      `zoom ${s.zoom.actual.toFixed(2)} m (learned ${learned >= 0 ? "+" : ""}${learned.toFixed(0)} cm)`,
      `line of sight ${visible ? "clear" : "blocked"}${s.camera.tool_pixel ? "" : ", tool out of view"}`,
    ];
    context.font = "13px system-ui, sans-serif";
    lines.forEach((line, index) => {
      const y = 18 + 17 * index;
      context.fillStyle = "#000a";
      context.fillRect(6, y - 13, context.measureText(line).width + 8, 17);
      context.fillStyle = "#fff";
      context.fillText(line, 10, y);
    });
  }

  /** Which of video and rendered view shows, the notice over it, the status bar's text. */
  layout() {
    const configured = Boolean(this.status && this.status.configured);
    const video = configured && this.preferVideo;
    this.toggle.hidden = !configured;
    this.toggle.textContent = video ? "Show rendered view" : "Show camera video";
    // The rendered view chosen, the video stays on screen as an inset: the robots move
    // only while the console shows the camera's video (LCP_VIDEO_HALT_MS).
    const stereo = configured && Boolean(this.status.stereo);
    const mode = stereo ? this.stereoMode.value : "left";
    this.stereoMode.hidden = !stereo || !video;
    this.eyes.className = `eyes-${mode}`;
    this.eyes.classList.toggle("inset", configured && !video);
    this.video.hidden = !configured;
    this.rightVideo.hidden = !(stereo && video && mode !== "left");
    this.frame.hidden = video;
    const lost = configured && this.status.status !== "live";
    const age = this.frameAgeMs();
    const stale = configured && !lost && (age === null || age > STALE_MS);
    this.notice.hidden = !(configured && (lost || stale));
    let text = `camera video lost: no frame for over ${STALE_MS / 1000} s`;
    if (lost) text = `camera lost${this.status.error ? `: ${this.status.error}` : ""}`;
    else if (age === null) text = "connecting to the camera…";
    this.notice.textContent = text;
    // Said once when it appears or changes (the page's one live region), never each redraw.
    const said = this.notice.hidden ? "" : text;
    if (said !== this.said) {
      if (said) this.onNotice(said);
      else if (!this.said.startsWith("connecting")) this.onNotice("camera video back");
      this.said = said;
    }
    const now = performance.now();
    this.displayed = this.displayed.filter((t) => t > now - FPS_WINDOW_MS);
    const fps = this.displayed.length > 1
      ? ((this.displayed.length - 1) * 1000) / (this.displayed.at(-1) - this.displayed[0]) : 0;
    if (!configured) this.onFigures("none");
    else if (lost || (stale && age !== null)) this.onFigures("lost");
    else {
      const latency = this.latencyMs === null ? "" : `, ${Math.round(this.latencyMs)} ms`;
      this.onFigures(`${fps.toFixed(0)} fps${latency}`);
    }
  }
}

/** Wait until the peer has gathered its ICE candidates, or ``maxMs`` at most. */
function gathered(peer, maxMs) {
  if (peer.iceGatheringState === "complete") return Promise.resolve();
  return new Promise((resolve) => {
    const done = () => { clearTimeout(timer); peer.removeEventListener("icegatheringstatechange", check); resolve(); };
    const check = () => { if (peer.iceGatheringState === "complete") done(); };
    const timer = setTimeout(done, maxMs);
    peer.addEventListener("icegatheringstatechange", check);
  });
}
