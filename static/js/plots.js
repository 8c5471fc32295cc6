// The time plots (uPlot, the global from vendor/uPlot.iife.min.js): tension at the anchor,
// unstretched length and winch speed of every cable over the last 600 frames, each cable in
// its fixed colour (as the table's swatches and the 3-D labels), the cables after the third
// dashed so that symmetric pairs stay visible, the tension limits as lines, a UTC axis when the
// frames have one, a legend with the values under the cursor and a line at the shown frame.
// A simulation's playback (showSimPlots) puts its whole run in them instead — tension at the
// cabin, unstretched length, the cabin's offset from the commanded equilibrium — with a line at
// the sample shown (setPlotMarker), until resetPlots.
import { default_max_winch_speed_m_s } from '../pkg/feedtrack_web.js';
import { $, state, cableColor, NO_SOLUTION_WORDS } from './state.js';

const plot = { x: [], tension: [], length: [], rate: [], u: [], cables: 0, utc: false, limits: null, sim: false, marker: null, noData: '' };
const maxPoints = 600;

const utcLabel = (v) => new Date(v * 1000).toISOString().slice(11, 19);

/** The axes' font (CSS px at devicePixelRatio 1). */
const AXIS_FONT = '11px ui-monospace, monospace';
let measureCtx = null;
/** Width of `text` in the axes' font, CSS px. */
function textWidth(text) {
  measureCtx = measureCtx || document.createElement('canvas').getContext('2d');
  measureCtx.font = AXIS_FONT;
  return measureCtx.measureText(text).width;
}
/** Least distance between two time ticks, CSS px: the widest label and a gap. */
const tickSpace = (utc) => textWidth(utc ? '00:00:00' : '-00000.0') + 24;

/** One series per cable, in the cable's colour (cables 4… dashed). */
const cableSeries = (n) => Array.from({ length: n }, (_, i) => ({
  label: String(i + 1), stroke: cableColor(i), width: i < 3 ? 2 : 1.6, dash: i < 3 ? undefined : [5, 3],
}));

function makePlot(el, title, unit, n, fmt, lines, minSpan, series = cableSeries(n), include = []) {
  // The y range fits the data (so that the cables can be told apart), widened to a limit
  // that is near (and to every value of `include`); a limit out of range is written at the
  // edge it lies beyond.
  const range = (u, lo, hi) => {
    if (lo == null || hi == null) return [0, 1];
    for (const v of include) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    // At least `minSpan` tall, so that the axis keeps readable ticks.
    if (hi - lo < minSpan) {
      const mid = 0.5 * (lo + hi);
      lo = mid - 0.5 * minSpan;
      hi = mid + 0.5 * minSpan;
    }
    const span = hi - lo || Math.abs(hi) || 1;
    for (const [v] of lines()) {
      if (v < lo && lo - v < 0.5 * span) lo = v;
      if (v > hi && v - hi < 0.5 * span) hi = v;
    }
    const pad = 0.08 * (hi - lo || Math.abs(hi) || 1);
    return [lo - pad, hi + pad];
  };
  const marks = {
    hooks: {
      draw: [(u) => {
        const ctx = u.ctx;
        const dpr = devicePixelRatio;
        ctx.save();
        ctx.textAlign = 'left';
        ctx.textBaseline = 'alphabetic';
        const labels = [];
        const out = [];
        const empty = !!plot.noData && !plot.sim;
        if (empty) {
          // No solution over the whole window (parked): said, instead of empty axes and limits.
          ctx.fillStyle = '#8fa1b6';
          ctx.font = `${13 * dpr}px sans-serif`;
          ctx.textAlign = 'center';
          ctx.fillText(plot.noData, u.bbox.left + u.bbox.width / 2, u.bbox.top + u.bbox.height / 2);
          ctx.textAlign = 'left';
        }
        // Limit lines (dashed red), their values written at the left end, over the oldest data
        // (the newest is at the right); a limit beyond the range is said beside the title.
        for (const [v, label] of empty ? [] : lines()) {
          const y = u.valToPos(v, 'y', true);
          if (y < u.bbox.top) { out.push(`↑ ${label} above`); continue; }
          if (y > u.bbox.top + u.bbox.height) { out.push(`↓ ${label} below`); continue; }
          ctx.strokeStyle = '#ff5c5c';
          ctx.setLineDash([6 * dpr, 4 * dpr]);
          ctx.lineWidth = 1.5 * dpr;
          ctx.beginPath();
          ctx.moveTo(u.bbox.left, y);
          ctx.lineTo(u.bbox.left + u.bbox.width, y);
          ctx.stroke();
          ctx.setLineDash([]);
          ctx.font = `${10 * dpr}px sans-serif`;
          const tw = ctx.measureText(label).width;
          const ty = y - 3 * dpr < u.bbox.top + 10 * dpr ? y + 11 * dpr : y - 3 * dpr;
          ctx.fillStyle = 'rgba(22, 32, 46, 0.55)';
          ctx.fillRect(u.bbox.left + 2, ty - 9 * dpr, tw + 4, 11 * dpr);
          ctx.fillStyle = '#ff8080';
          ctx.fillText(label, u.bbox.left + 4, ty);
          labels.push({ left: (u.bbox.left + 2) / dpr, right: (u.bbox.left + 6 + tw) / dpr });
        }
        u.limitLabels = labels;
        // A limit beyond the range: said under the title, outside the plotting area.
        const note = out.join(' · ');
        if (u.outNote !== note) {
          u.outNote = note;
          let el = u.root.querySelector('.limits-out');
          if (!el) {
            el = document.createElement('span');
            el.className = 'limits-out';
            u.root.querySelector('.u-title').appendChild(el);
          }
          el.textContent = note;
        }
        // The shown frame (or the simulation's sample shown).
        const shown = plot.sim ? plot.marker : (state.frame && plot.x.length ? plot.x[plot.x.length - 1] : null);
        if (shown !== null && shown !== undefined && !empty) {
          const x = u.valToPos(shown, 'x', true);
          ctx.setLineDash([]);
          ctx.strokeStyle = '#ffb347';
          ctx.lineWidth = 1.5 * dpr;
          ctx.beginPath();
          ctx.moveTo(x, u.bbox.top);
          ctx.lineTo(x, u.bbox.top + u.bbox.height);
          ctx.stroke();
        }
        ctx.restore();
      }],
    },
  };
  return new uPlot({
    width: Math.max(200, el.parentElement.clientWidth - 8), height: 160, title,
    scales: {
      // No data or one point: a short span around it (never an empty six-hour axis).
      x: { time: false, range: (u, lo, hi) => (lo == null ? [0, 1] : hi - lo < 1 ? [lo - 1, lo + 1] : [lo, hi]) },
      y: { range },
    },
    axes: [
      // Whole seconds, minutes and hours only, so that no two ticks read the same; ticks at
      // least a label's width and a gap apart, so that no two labels touch at any width.
      { stroke: '#8fa1b6', label: plot.utc ? 'UTC' : 't (s)', size: 34, labelSize: 14, font: AXIS_FONT,
        space: () => tickSpace(plot.utc),
        incrs: [1, 2, 5, 10, 15, 30, 60, 120, 300, 600, 900, 1800, 3600, 7200, 10800, 21600, 43200, 86400],
        values: plot.utc ? (u, splits) => splits.map(utcLabel) : undefined },
      { stroke: '#8fa1b6', label: unit, size: 58, labelSize: 14, space: 18, font: AXIS_FONT,
        values: (u, splits) => (plot.noData && !plot.sim ? splits.map(() => '') : splits.map((v) => +v.toFixed(6))) },
    ],
    series: [
      { label: plot.utc ? 'UTC' : 't', value: (u, v) => (v == null ? '—' : plot.utc ? utcLabel(v) : v.toFixed(1) + ' s') },
      ...series.map((sr) => ({ ...sr, points: { show: false }, value: (u, v) => (v == null ? '—' : fmt(v)) })),
    ],
    legend: { show: true, live: true },
    cursor: { drag: { x: false, y: false } },
    plugins: [marks],
  }, [[], ...series.map(() => [])], el);
}

/** The plans' winch-speed limit (POST /plan's default max_winch_speed_m_s, an assumption). */
const winchLimits = () => {
  const v = 1000 * default_max_winch_speed_m_s();
  return [[v, `+${v} mm/s (plan limit, assumed)`], [-v, `−${v} mm/s`]];
};

/** Empty plots for `n` cables; `limits` [min, max] N draws the tension limits ([] none,
 * undefined: as before); `utc` sets the time axis (undefined: as before). */
export function resetPlots(n, limits, utc) {
  plot.cables = n;
  plot.sim = false;
  plot.marker = null;
  if (limits !== undefined) plot.limits = limits && limits.length === 2 ? limits : null;
  if (utc !== undefined) plot.utc = utc;
  plot.x = [];
  plot.tension = Array.from({ length: n }, () => []);
  plot.length = Array.from({ length: n }, () => []);
  plot.rate = Array.from({ length: n }, () => []);
  for (const u of plot.u) u.destroy();
  const lim = () => (plot.limits ? [[plot.limits[0] / 1000, `min ${plot.limits[0] / 1000} kN`], [plot.limits[1] / 1000, `max ${plot.limits[1] / 1000} kN`]] : []);
  plot.u = [
    makePlot($('plot-tension'), 'tension at the anchor', 'kN', n, (v) => v.toFixed(1), lim, 10),
    makePlot($('plot-length'), 'unstretched length', 'm', n, (v) => v.toFixed(2), () => [], 1),
    makePlot($('plot-rate'), 'winch speed dL0/dt', 'mm/s', n, (v) => v.toFixed(2), winchLimits, 2),
  ];
  state.plotColors = Array.from({ length: n }, (_, i) => cableColor(i));
}

/** Adds frame `f` (a new time); starts over when the time goes back (loop or seek). A frame
 * without a solution adds a gap. */
export function pushPlot(f) {
  if (plot.sim) return;       // a simulation's playback holds the plots
  const utc = !!f.utc;
  const x = utc ? Date.parse(f.utc) / 1000 : f.t_s;
  if (utc !== plot.utc) resetPlots(plot.cables, undefined, utc);
  const last = plot.x.length ? plot.x[plot.x.length - 1] : -Infinity;
  if (x < last) resetPlots(plot.cables);      // looped or sought back
  else if (x === last) return;
  plot.x.push(x);
  for (let i = 0; i < plot.cables; i++) {
    const c = f.cables[i];
    plot.tension[i].push(c ? c.tension_anchor_n / 1000 : null);
    plot.length[i].push(c ? c.unstretched_length_m : null);
    plot.rate[i].push(c ? c.length_rate_m_s * 1000 : null);
  }
  if (plot.x.length > maxPoints) {
    plot.x.shift();
    for (const s of [plot.tension, plot.length, plot.rate]) s.forEach((a) => a.shift());
  }
}

export function drawPlots() {
  if (!plot.u.length || plot.sim) return;
  // Not one solved instant in the window: no data to plot (the cabin is parked).
  const none = plot.x.length > 0 && plot.tension.every((a) => a.every((v) => v === null));
  const f = state.frame;
  plot.noData = none ? `no data — parked${f && f.status ? ` (${NO_SOLUTION_WORDS[f.status] || f.status})` : ''}` : '';
  state.plotNoData = plot.noData;
  plot.u[0].setData([plot.x, ...plot.tension]);
  plot.u[1].setData([plot.x, ...plot.length]);
  plot.u[2].setData([plot.x, ...plot.rate]);
  // The legend shows the latest values unless the cursor is over a plot (then its values).
  for (const u of plot.u) if (!(u.cursor.left >= 0) && plot.x.length) u.setLegend({ idx: plot.x.length - 1 });
}

/** A simulation's whole run in the plots (sample times `t`, s): `tension` and `length` per
 * cable (kN, m), `offset` the cabin's offset {label, data: [mm]} series (x, y, z; from the
 * commanded equilibrium, or from the start without it). */
export function showSimPlots({ t, tension, length, offset, offsetTitle, lengthPlot, offsetLines }) {
  // lengthPlot: another middle plot ({title, unit, fmt, minSpan}: a closed loop's corrections);
  // offsetLines: limit lines of the last one (a closed loop's budget), always in its range.
  const n = tension.length;
  plot.cables = n;
  plot.utc = false;
  for (const u of plot.u) u.destroy();
  const lim = () => (plot.limits ? [[plot.limits[0] / 1000, `min ${plot.limits[0] / 1000} kN`], [plot.limits[1] / 1000, `max ${plot.limits[1] / 1000} kN`]] : []);
  const axes = ['#ff6b6b', '#7ee787', '#5cc8ff'];
  plot.u = [
    makePlot($('plot-tension'), 'SIMULATED tension at the cabin', 'kN', n, (v) => v.toFixed(2), lim, 1),
    lengthPlot
      ? makePlot($('plot-length'), lengthPlot.title, lengthPlot.unit, n, lengthPlot.fmt, () => [], lengthPlot.minSpan)
      : makePlot($('plot-length'), 'SIMULATED unstretched length', 'm', n, (v) => v.toFixed(3), () => [], 0.1),
    makePlot($('plot-rate'), offsetTitle, 'mm', offset.length, (v) => v.toFixed(1), offsetLines || (() => []), 2,
      offset.map((o, i) => ({ label: o.label, stroke: axes[i % axes.length], width: 1.8 })),
      // The budget line always in view: the feed error's axis from 0 to past it.
      offsetLines ? [0, ...offsetLines().map((l) => 1.05 * l[0])] : []),
  ];
  plot.sim = true;
  plot.marker = t.length ? t[0] : null;
  plot.u[0].setData([t, ...tension]);
  plot.u[1].setData([t, ...length]);
  plot.u[2].setData([t, ...offset.map((o) => o.data)]);
  state.simPlot = { points: t.length, series: [n, n, offset.length], titles: [$('plot-tension'), $('plot-length'), $('plot-rate')].map((e) => e.textContent.split('\n')[0]),
    lines: (offsetLines ? offsetLines() : []).map((l) => l[1]) };
}

/** The simulation's sample shown: its line on the plots and its values in their legends. */
export function setPlotMarker(t, idx) {
  if (!plot.sim) return;
  plot.marker = t;
  for (const u of plot.u) {
    if (!(u.cursor.left >= 0)) u.setLegend({ idx });
    u.redraw(false);
  }
}

// The plots follow their panel's width.
new ResizeObserver(() => {
  for (const u of plot.u) {
    const w = Math.max(200, u.root.parentElement.clientWidth - 8);
    if (Math.abs(u.width - w) > 1) u.setSize({ width: w, height: u.height });
  }
}).observe($('plots'));

/** For the tests: per plot, the time axis's labels (text, centre and width in CSS px) and the
 * limit labels drawn in the plotting area (their left and right, and the area's). */
state.plotLayout = () => plot.u.map((u) => {
  const ax = u.axes[0];
  const splits = ax._splits || [];
  const values = ax._values || [];
  return {
    width: u.width,
    ticks: splits.map((v, i) => ({ text: String(values[i]), x: u.valToPos(v, 'x'), w: textWidth(String(values[i])) })),
    labels: u.limitLabels || [],
    area: { left: u.bbox.left / devicePixelRatio, width: u.bbox.width / devicePixelRatio },
    outNote: u.outNote || '',
  };
});
