// The time plots (uPlot, the global from vendor/uPlot.iife.min.js): tension at the anchor and
// unstretched length of every cable, the last 600 frames, with a cursor line at the shown frame.
import { $, state } from './state.js';

const plot = { t: [], tension: [], length: [], uT: null, uL: null, cables: 0 };
const colors = ['#ff7f0e', '#1f77b4', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
const maxPoints = 600;

function makePlot(el, label, unit, n) {
  const cursorLine = {
    hooks: {
      draw: [(u) => {
        if (!state.frame) return;
        const x = u.valToPos(state.frame.t_s, 'x', true);
        const ctx = u.ctx;
        ctx.save();
        ctx.strokeStyle = '#ffb347';
        ctx.lineWidth = 1.5 * devicePixelRatio;
        ctx.beginPath();
        ctx.moveTo(x, u.bbox.top);
        ctx.lineTo(x, u.bbox.top + u.bbox.height);
        ctx.stroke();
        ctx.restore();
      }],
    },
  };
  return new uPlot({
    width: Math.max(200, el.clientWidth - 8), height: 170, title: label,
    scales: { x: { time: false } },
    axes: [{ stroke: '#8fa1b6', label: 't (s)' }, { stroke: '#8fa1b6', label: unit, size: 60 }],
    series: [{}, ...Array.from({ length: n }, (_, i) => ({ label: 'cable ' + (i + 1), stroke: colors[i % colors.length], width: 1.5, points: { show: false } }))],
    legend: { show: false },
    plugins: [cursorLine],
  }, [[], ...Array.from({ length: n }, () => [])], el);
}

/** Empty plots for `n` cables. */
export function resetPlots(n) {
  plot.cables = n;
  plot.t = [];
  plot.tension = Array.from({ length: n }, () => []);
  plot.length = Array.from({ length: n }, () => []);
  for (const u of [plot.uT, plot.uL]) if (u) u.destroy();
  plot.uT = makePlot($('plot-tension'), 'tension at the anchor', 'kN', n);
  plot.uL = makePlot($('plot-length'), 'unstretched length', 'm', n);
}

/** Adds frame `f` (a new time); starts over when the time goes back (loop or seek). */
export function pushPlot(f) {
  if (!f.cables.length) return;
  const last = plot.t.length ? plot.t[plot.t.length - 1] : -Infinity;
  if (f.t_s < last) resetPlots(plot.cables);      // looped or sought back
  else if (f.t_s === last) return;
  plot.t.push(f.t_s);
  f.cables.forEach((c, i) => {
    plot.tension[i].push(c.tension_anchor_n / 1000);
    plot.length[i].push(c.unstretched_length_m);
  });
  if (plot.t.length > maxPoints) {
    plot.t.shift();
    plot.tension.forEach((s) => s.shift());
    plot.length.forEach((s) => s.shift());
  }
}

export function drawPlots() {
  if (!plot.uT) return;
  plot.uT.setData([plot.t, ...plot.tension]);
  plot.uL.setData([plot.t, ...plot.length]);
}
