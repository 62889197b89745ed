// The status bar (#status-bar) and the halt line, from the service's states and the input
// link's figures; and what is said of the mode: announced when it changes, noticed when
// the robots stop without the operator asking.

import { $, setOnce, show } from "/static/dom.js";
import { notice } from "/static/notices.js";

const STOP_ASKED_MS = 2000; // [ms] a stop within this of the page asking for one was asked for

/** The bar: the mode, halt and control at once; its other figures when redrawn. */
export class StatusBar {
  /** @param {import("/static/link.js").InputLink} link the input link, for the line's figures */
  constructor(link) {
    this.link = link;
    this.announced = null; // the mode's announcement last made
    this.lastMode = null; // the previous state's mode ("running" while holding)
    this.stopAskedAt = -Infinity; // [ms] performance.now() when the page last asked for a stop
    this.linkWarned = null; // why the line was poor at the last redraw (null: it was not)
  }

  /** The page asked for a stop (an e-stop, a release of control): it is not noticed. */
  stopAsked() {
    this.stopAskedAt = performance.now();
  }

  /**
   * A state from the service (50 a second). What the operator must see at once (the mode,
   * a halt and its reason, who has control) is shown here; the rest of the bar and the
   * plots are redrawn by refreshDisplay (static/console.js) 4 times a second: every change
   * of the page is painted and composited, in software when there is no GPU, on the CPU the
   * input loop and the 3D views need.
   */
  onState(s) {
    show("st-mode", s.holding ? "holding" : s.mode); // a hold resumes when input returns
    setOnce($("st-mode"), "className", `mode-${s.mode}`);
    const halt = s.halt_reason ? `Halted: ${s.halt_reason}` : "";
    show("halt-reason", halt);
    // Only a change of mode or halt reason is announced (role="status"), never the bar.
    const announcement = s.mode === "running" ? "Running" : `${s.mode === "estop" ? "E-stop" : "Halted"}`
      + (s.halt_reason ? `: ${s.halt_reason}` : "");
    if (announcement !== this.announced) {
      this.announced = announcement;
      notice(announcement, "status");
    }
    // A stop the operator did not ask for stays in the notices (a stale-input halt is shown
    // for one state only before the reason turns to "release and press the deadman"). Not
    // a released deadman, nor a stop this page asked for (e-stop, release of control).
    const asked = performance.now() - this.stopAskedAt < STOP_ASKED_MS;
    // A hold is counted in the bar's line figures, not noticed one by one.
    if (this.lastMode === "running" && s.mode !== "running" && s.halt_reason !== "deadman released"
        && !asked && !s.holding) {
      notice(`${s.mode === "estop" ? "e-stop" : "halted"}: ${s.halt_reason}`);
    }
    this.lastMode = s.holding ? "running" : s.mode; // a hold that ends in a halt is noticed
    show("st-control", `${s.controller ? "you" : s.controller_name || "nobody"} · ${s.observers} observing`);
  }

  /** The line's figures in the bar, and a notice when it turns too poor to drive well. */
  showLine() {
    const f = this.link.figures();
    if (f.rttMs !== null) show("st-rtt", `${f.rttMs.toFixed(0)} ms`);
    const loss = f.loss === null ? "–" : `${(100 * f.loss).toFixed(1)} %`;
    const channel = f.channel ? `channel${f.channelLoss === null ? "" : ` ${(100 * f.channelLoss).toFixed(1)} % lost`}`
      : "websocket only";
    show("st-line", `jitter ${f.jitterMs.toFixed(0)} ms · lost ${loss} · ${f.holdsPerMinute.toFixed(0)} holds/min · ${channel}`);
    setOnce($("st-line"), "className", f.poor ? "line-poor" : "");
    if (f.poor && this.linkWarned === null) {
      notice(`the line is poor (${f.poor}): the robots may hold, or halt`);
    }
    this.linkWarned = f.poor;
  }

  /** The bar's other figures from one state. */
  showFigures(s) {
    show("st-input-age", s.input_age_ms === null ? "–" : `${s.input_age_ms.toFixed(0)} ms`);
    show("st-late", String(s.late_ticks));
    show("st-operator", s.operator);
    show("st-tool", s.tool);
    show("st-zoom", `${s.zoom.actual.toFixed(3)} m`);
    show("st-learned", `${s.zoom.commanded.toFixed(3)} m (${s.zoom.learned_offset >= 0 ? "+" : ""}`
      + `${s.zoom.learned_offset.toFixed(3)})`);
    show("st-units", String(s.memory.units));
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
  }
}
