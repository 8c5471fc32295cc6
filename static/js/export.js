// Downloads: the view as PNG, composited with the legend, the time, the source, the mode and
// every cable's values (taken right after a draw, while the canvas holds the frame); and the
// whole shown trajectory as CSV with the server's columns (POST /api/v1/trajectory live, the
// same encoder in the page offline).
import { trajectory_csv, legend_gradient } from '../pkg/feedtrack_web.js';
import { $, state, cableColor } from './state.js';
import { notice } from './readouts.js';
import { simSample } from './simulate.js';

let wantShot = false;
let transportMode = 'offline';

export function setupExport(mode) {
  transportMode = mode;
  $('shot').addEventListener('click', () => { wantShot = true; });
  $('csv').addEventListener('click', () => exportCsv().catch((e) => notice('CSV: ' + (e.message || e), 'error')));
}

function download(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

/** Height of the composited strip below the view, CSS px. */
export const STRIP_PX = 150;

function gradientStops() {
  // "rgb(r, g, b) p%, …" → [[p, 'rgb(…)'], …]
  return legend_gradient().split(/,\s*(?=rgb)/).map((s) => {
    const m = s.match(/(rgb\([^)]*\))\s+([\d.]+)%/);
    return m ? [Number(m[2]) / 100, m[1]] : null;
  }).filter(Boolean);
}

/** The page's overlay (tower and cable numbers, north arrow, scale bar) onto the image, so
 * that the picture can be oriented. */
function drawOverlayOn(g) {
  g.font = '600 11px ui-monospace, monospace';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  for (const el of document.querySelectorAll('#overlay .label3d')) {
    if (el.style.display === 'none') continue;
    const x = parseFloat(el.style.left), y = parseFloat(el.style.top);
    if (!isFinite(x) || !isFinite(y)) continue;
    const wdt = g.measureText(el.textContent).width + 6;
    g.fillStyle = el.classList.contains('cable') ? el.style.background : 'rgba(15, 23, 34, 0.8)';
    g.fillRect(x - wdt / 2, y - 7, wdt, 14);
    g.fillStyle = el.classList.contains('cable') ? '#0f1722' : '#dfe7f1';
    g.fillText(el.textContent, x, y);
  }
  const view = $('view').getBoundingClientRect();
  const c = $('compass').getBoundingClientRect();
  const ang = Number($('compass').dataset.angle || 0) * Math.PI / 180;
  const cx = c.left - view.left + c.width / 2, cy = c.top - view.top + c.height / 2;
  g.save();
  g.translate(cx, cy);
  g.fillStyle = 'rgba(15, 23, 34, 0.7)';
  g.beginPath(); g.arc(0, 0, 20, 0, 2 * Math.PI); g.fill();
  g.rotate(ang);
  g.fillStyle = '#ff6b6b';
  g.beginPath(); g.moveTo(0, -16); g.lineTo(6, -2); g.lineTo(-6, -2); g.closePath(); g.fill();
  g.restore();
  g.fillStyle = '#dfe7f1';
  g.fillText('N', cx, cy + 8);
  const bar = $('scale-bar');
  if (!bar.hidden) {
    const b = $('scale-line').getBoundingClientRect();
    const x0 = b.left - view.left, y0 = b.top - view.top;
    g.strokeStyle = '#ffffff';
    g.lineWidth = 2;
    g.beginPath(); g.moveTo(x0, y0); g.lineTo(x0, y0 + 6); g.lineTo(x0 + b.width, y0 + 6); g.lineTo(x0 + b.width, y0); g.stroke();
    g.fillText($('scale-text').textContent, x0 + b.width / 2, y0 + 16);
  }
  g.textAlign = 'left';
  g.textBaseline = 'alphabetic';
}

/** The view with its legend, time, source and values below it, on one 2-D canvas. */
export function composite(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const strip = Math.round(STRIP_PX * dpr);
  const out = document.createElement('canvas');
  out.width = canvas.width;
  out.height = canvas.height + strip;
  const g = out.getContext('2d');
  g.drawImage(canvas, 0, 0);
  g.fillStyle = '#0f1722';
  g.fillRect(0, canvas.height, out.width, strip);
  g.scale(dpr, dpr);
  drawOverlayOn(g);
  const top = canvas.height / dpr;
  if (state.sim && state.sim.active) {
    // On the picture itself too: a simulation, not the live state.
    g.strokeStyle = '#8f6bff';
    g.lineWidth = 4;
    g.strokeRect(2, 2, canvas.width / dpr - 4, top - 4);
    g.font = '700 13px sans-serif';
    const label = 'SIMULATION PLAYBACK — not the live state';
    const w = g.measureText(label).width + 12;
    g.fillStyle = 'rgba(106, 75, 216, 0.92)';
    g.fillRect(8, 8, w, 20);
    g.fillStyle = '#ffffff';
    g.fillText(label, 14, 23);
  }
  const sim = state.sim && state.sim.active ? simSample() : null;
  const f = sim ? null : state.frame;
  const scn = state.scenario;
  g.fillStyle = sim ? '#c9b8ff' : '#dfe7f1';
  g.font = '600 14px sans-serif';
  const src = $('source-head').textContent || '';
  const mode = sim ? 'SIMULATION PLAYBACK (not the live state)' : ($('mode-badge').textContent || state.mode);
  g.fillText(`feedtrack · ${mode} · ${src}`.slice(0, 160), 10, top + 20);
  g.font = '12px ui-monospace, monospace';
  g.fillStyle = '#dfe7f1';
  g.fillText(sim ? 'simulated ' + $('sim-clock').textContent + ' · ' + $('wall').textContent
    : $('clock').textContent + ' · ' + $('wall').textContent + (state.stale ? ' · ' + $('age').textContent : ''), 10, top + 38);
  // Tension legend (the viewer's colour scale) with the limits.
  const [lo, hi] = state.view.viewer.tension_range();
  const x0 = 10, y0 = top + 50, bw = 220;
  const grad = g.createLinearGradient(x0, 0, x0 + bw, 0);
  for (const [p, c] of gradientStops()) grad.addColorStop(p, c);
  g.fillStyle = grad;
  g.fillRect(x0, y0, bw, 14);
  g.fillStyle = '#dfe7f1';
  g.font = '11px sans-serif';
  g.fillText(`cable tension ${(lo / 1000).toFixed(0)}–${(hi / 1000).toFixed(0)} kN`, x0, y0 + 28);
  const lim = state.view.viewer.tension_limits();
  for (const v of lim) {
    const x = x0 + bw * (v - lo) / (hi - lo);
    g.fillStyle = '#ffffff';
    g.fillRect(x - 1, y0 - 3, 2, 20);
  }
  if (lim.length) g.fillText(`limits ${lim[0] / 1000}–${lim[1] / 1000} kN`, x0, y0 + 42);
  // Every cable's values.
  g.font = '11px ui-monospace, monospace';
  const cx = 260;
  g.fillStyle = '#8fa1b6';
  if (!sim) g.fillText('#   L0 m       dL0/dt mm/s  T anchor kN  state', cx, top + 54);
  (f ? f.cables : []).forEach((c, i) => {
    const y = top + 68 + 12 * i;
    g.fillStyle = cableColor(i);
    g.fillRect(cx, y - 9, 9, 9);
    g.fillStyle = '#dfe7f1';
    g.fillText(`${String(i + 1).padEnd(3)} ${c.unstretched_length_m.toFixed(3).padStart(9)}  ${(c.length_rate_m_s * 1000).toFixed(2).padStart(10)}  ${(c.tension_anchor_n / 1000).toFixed(2).padStart(10)}  ${c.within_limits ? 'ok' : 'LIMIT'}`, cx + 14, y);
  });
  if (sim) {
    g.fillStyle = '#8fa1b6';
    g.fillText('#   L0 m       T body kN    T anchor kN  (simulated)', cx, top + 54);
    sim.cables.forEach((c, i) => {
      const y = top + 68 + 12 * i;
      g.fillStyle = cableColor(i);
      g.fillRect(cx, y - 9, 9, 9);
      g.fillStyle = '#dfe7f1';
      g.fillText(`${String(i + 1).padEnd(3)} ${c.unstretched_length_m.toFixed(3).padStart(9)}  ${(c.tension_body_n / 1000).toFixed(2).padStart(10)}  ${(c.tension_anchor_n / 1000).toFixed(2).padStart(10)}`, cx + 14, y);
    });
  }
  if (f && !f.cables.length) {
    g.fillStyle = '#ff8080';
    g.fillText(`no solution at this instant (${f.status}): the cabin is shown parked`, cx, top + 70);
  }
  if (scn) {
    g.fillStyle = '#8fa1b6';
    g.fillText(`${scn.preset} · assumptions: see the page`, 10, top + STRIP_PX - 10);
  }
  return out;
}

/** Call right after drawing, in the same task: the canvas still holds the frame. */
export function afterRender(canvas) {
  if (!wantShot) return;
  wantShot = false;
  const out = composite(canvas);
  state.lastShot = { width: out.width, height: out.height, view_height: canvas.height, url: out.toDataURL('image/png') };
  out.toBlob((b) => b && download('feedtrack.png', b), 'image/png');
}

/** The whole shown trajectory, as `POST /api/v1/trajectory` with `Accept: text/csv` answers. */
async function exportCsv() {
  const scn = state.scenario;
  if (!scn) return;
  const request = JSON.stringify({ preset: scn.preset, trajectory: scn.trajectory });
  let text;
  if (transportMode === 'live') {
    const r = await fetch('api/v1/trajectory', { method: 'POST', body: request, headers: { 'Content-Type': 'application/json', Accept: 'text/csv' } });
    text = await r.text();
    if (!r.ok) throw new Error(JSON.parse(text).error.message);
  } else {
    text = trajectory_csv(request);
  }
  state.lastCsv = text;
  download('feedtrack-trajectory.csv', new Blob([text], { type: 'text/csv' }));
}
