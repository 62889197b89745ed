// A small time plot on a canvas: a few named series against time, the last `span` seconds.

/** Smallest span of the value axis, so that flat values still get distinct labels. */
export const MIN_SPAN = 0.01;

/** The value axis [lo, hi]: at least MIN_SPAN wide, centred on flat data. */
export function axisRange(lo, hi) {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [0, 1];
  if (hi - lo >= MIN_SPAN) return [lo, hi];
  const middle = (lo + hi) / 2;
  return [middle - MIN_SPAN / 2, middle + MIN_SPAN / 2];
}

/** Decimals that tell the three labels lo, middle, hi apart (2 to 6). */
export function labelDigits(lo, hi) {
  const step = (hi - lo) / 2;
  return Math.min(6, Math.max(2, Math.ceil(-Math.log10(step)) + 1));
}

export class TimePlot {
  constructor(canvas, { span = 60, series = [], min = null, max = null, unit = "" } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.span = span; // [s]
    this.series = series.map((s) => ({ ...s, points: [] }));
    this.fixed = [min, max];
    this.unit = unit;
  }

  add(time, values) {
    this.series.forEach((s, i) => {
      s.points.push([time, values[i]]);
      while (s.points.length && s.points[0][0] < time - this.span) s.points.shift();
    });
  }

  draw() {
    const { ctx, canvas } = this;
    const w = canvas.width, h = canvas.height, pad = 44;
    ctx.clearRect(0, 0, w, h);
    const all = this.series.flatMap((s) => s.points);
    if (!all.length) return;
    const t1 = Math.max(...all.map((p) => p[0])), t0 = t1 - this.span;
    let lo = this.fixed[0] ?? Infinity, hi = this.fixed[1] ?? -Infinity;
    for (const p of all) {
      if (this.fixed[0] === null) lo = Math.min(lo, p[1]);
      if (this.fixed[1] === null) hi = Math.max(hi, p[1]);
    }
    [lo, hi] = axisRange(lo, hi);
    const digits = labelDigits(lo, hi);
    const x = (t) => pad + ((t - t0) / this.span) * (w - pad - 6);
    const y = (v) => h - 14 - ((v - lo) / (hi - lo)) * (h - 22);
    ctx.strokeStyle = "#333"; ctx.fillStyle = "#9aa0a6"; ctx.font = "10px sans-serif";
    for (const v of [lo, (lo + hi) / 2, hi]) {
      ctx.beginPath(); ctx.moveTo(pad, y(v)); ctx.lineTo(w, y(v)); ctx.stroke();
      ctx.fillText(v.toFixed(digits), 0, y(v) + 3);
    }
    ctx.fillText(`${this.span} s`, w - 30, h - 2);
    this.series.forEach((s, i) => {
      ctx.strokeStyle = s.color; ctx.lineWidth = 1.6; ctx.beginPath();
      s.points.forEach(([t, v], j) => (j ? ctx.lineTo(x(t), y(v)) : ctx.moveTo(x(t), y(v))));
      ctx.stroke();
      ctx.fillStyle = s.color; ctx.fillText(s.label, pad + 4 + i * 80, 10);
    });
  }
}
