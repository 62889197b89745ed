// The operator's memory for the mounted tool, from the service's states: the zoom it
// commands against the actual and nominal one, its corrections per minute, a notice when
// it adds a unit, where it started (#memory-origin), and its reset buttons.

import { TimePlot } from "/static/plot.js";
import { $, show } from "/static/dom.js";
import { notice } from "/static/notices.js";
import { api, failure } from "/static/rest.js";

const ZOOM_PLOT_SPAN_S = 60; // [s] of the zoom plot
const CORRECTIONS_PLOT_SPAN_S = 300; // [s] of the corrections plot
// A correction is a run of memory revisions with no pause of CORRECTION_PAUSE_S or more
// inside it; the plot shows those that began over the last CORRECTIONS_WINDOW_S.
const CORRECTION_PAUSE_S = 1.0; // [s]
const CORRECTIONS_WINDOW_S = 60; // [s] a minute: corrections per minute

/** Where the memory in use started, in words. */
function memoryOrigin(memory) {
  const from = memory.origin
    ? `started from the population (revision ${memory.origin.population}, `
      + `${memory.origin.operators} operator${memory.origin.operators === 1 ? "" : "s"})`
    : "started empty";
  return `${memory.units} units, ${from}`;
}

/** The memory's plots, figures and reset. */
export class MemoryPanel {
  constructor() {
    this.zoomPlot = new TimePlot($("zoom-plot"), {
      span: ZOOM_PLOT_SPAN_S, unit: "m",
      series: [
        { label: "actual", color: "#f08c1a" },
        { label: "commanded", color: "#4ea1ff" },
        { label: "nominal", color: "#666" },
      ],
    });
    this.correctionsPlot = new TimePlot($("corrections-plot"), {
      span: CORRECTIONS_PLOT_SPAN_S, min: 0, series: [{ label: "per minute", color: "#46a758" }],
    });
    this.memoryKey = null; // operator/tool/origin of the memory in the last state
    this.units = null; // its units then
    this.lastRevision = null; // its revision then
    this.lastChange = -Infinity; // [s] state time of its last revision
    this.corrections = []; // [s] state times the corrections began, over CORRECTIONS_WINDOW_S
    this.last = null; // the last state read
    $("memory-reset-population").addEventListener("click", () => this.reset("population"));
    $("memory-reset-empty").addEventListener("click", () => this.reset("empty"));
  }

  /** A state: the units added, the zoom, the corrections (drawn by draw()). */
  onState(s) {
    // Another operator, tool or start of the memory (a warm start, a reset) is no learning.
    const memoryKey = `${s.operator}/${s.tool}/${JSON.stringify(s.memory.origin ?? null)}`;
    const sameMemory = memoryKey === this.memoryKey;
    this.memoryKey = memoryKey;
    if (sameMemory && this.units !== null && s.memory.units > this.units) {
      notice(`the memory added a unit (${s.memory.units} now)`);
    }
    this.units = s.memory.units;
    this.zoomPlot.add(s.time, [s.zoom.actual, s.zoom.commanded, s.zoom.nominal]);
    if (sameMemory && this.lastRevision !== null && s.memory.revision > this.lastRevision) {
      if (s.time - this.lastChange >= CORRECTION_PAUSE_S) this.corrections.push(s.time);
      this.lastChange = s.time;
    }
    this.lastRevision = s.memory.revision;
    while (this.corrections.length && this.corrections[0] < s.time - CORRECTIONS_WINDOW_S) {
      this.corrections.shift();
    }
    this.correctionsPlot.add(s.time, [this.corrections.length]);
    this.last = s;
  }

  /** Where the memory of state ``s`` started, and the plots. */
  draw(s) {
    show("memory-origin", memoryOrigin(s.memory));
    this.zoomPlot.draw();
    this.correctionsPlot.draw();
  }

  /** Start the operator's memory for the mounted tool again: from the population or empty. */
  async reset(to) {
    const s = this.last;
    if (!s) return;
    if (!s.controller) { // the memory in the state is the one in control's
      notice("take control first: the memory shown is the operator's in control", "alert");
      return;
    }
    const words = to === "population" ? "start again from the population's" : "forget";
    if (!window.confirm(`${words} your memory for ${s.tool}?`)) return;
    const path = `/api/preferences/${encodeURIComponent(s.operator)}/${encodeURIComponent(s.tool)}/reset`;
    const answer = await api("POST", path, { to });
    if (answer.ok) notice(`memory for ${s.tool}: ${to === "population" ? "from the population" : "empty"}`);
    else notice(`could not reset the memory: ${failure(answer)}`, "alert");
  }
}
