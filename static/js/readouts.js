// What the page shows as text: the status line (with its data-* attributes for the tests), the
// connection line, the cabin's pose, the per-cable table, the clock and the assumptions.
import { $, state } from './state.js';

const status = $('status');

export function setError(msg) {
  // Browsers report this benign notice through window.onerror; it is not a failure.
  if (String(msg).includes('ResizeObserver loop')) return;
  if (!state.error) {
    state.error = String(msg);
    status.dataset.error = state.error;
    status.textContent = 'error: ' + state.error;
    console.error(msg);
  }
}

/** data-backend and data-mode, once the viewer exists. */
export function showSetup() {
  status.dataset.backend = state.backend;
  status.dataset.mode = state.mode;
}

export function showFrameCount() {
  status.dataset.frames = String(state.frames);
}

export function showStatus() {
  if (!state.error) status.textContent = `${state.backend} · ${state.mode} · ${state.frames} frames`;
}

export function setConn(text, good) {
  state.connection = text;
  const c = $('conn');
  c.textContent = text;
  c.className = good ? 'good' : 'bad';
}

/** A one-line message under the table (bench results, refused input, server errors). */
export function note(text) {
  $('benchout').textContent = text;
}

export function showAssumptions(m) {
  $('assumptions').replaceChildren(...(m.assumptions || []).map((a) => {
    const li = document.createElement('li');
    li.textContent = a;
    return li;
  }));
}

export function buildTable(n) {
  const body = $('cables').tBodies[0];
  body.replaceChildren();
  for (let i = 0; i < n; i++) {
    const tr = document.createElement('tr');
    tr.id = 'cable-' + (i + 1);
    for (let k = 0; k < 9; k++) tr.appendChild(document.createElement('td'));
    tr.cells[0].textContent = String(i + 1);
    body.appendChild(tr);
  }
}

const kN = (x) => (x / 1000).toFixed(2);

/** The cable table, the pose panel and the clock for frame `f`. */
export function showFrame(f) {
  const rows = $('cables').tBodies[0].rows;
  f.cables.forEach((c, i) => {
    const r = rows[i];
    if (!r) return;
    const v = [c.unstretched_length_m.toFixed(3), (c.length_rate_m_s * 1000).toFixed(2),
      kN(c.tension_body_n), kN(c.tension_anchor_n), kN(c.horizontal_tension_n),
      kN(c.vertical_force_anchor_n), c.anchor_azimuth_deg.toFixed(2), c.within_limits ? 'ok' : 'LIMIT'];
    v.forEach((x, k) => { r.cells[k + 1].textContent = x; });
    r.cells[8].className = c.within_limits ? '' : 'bad';
  });
  const [w, x, y, z] = f.quaternion_wxyz;
  const tilt = Math.acos(Math.max(-1, Math.min(1, 1 - 2 * (x * x + y * y)))) * 180 / Math.PI;
  const p = f.position_m;
  const sky = f.sky ? [['source', `az ${f.sky.azimuth_deg.toFixed(2)}° · el ${f.sky.elevation_deg.toFixed(2)}° · zenith ${f.sky.zenith_deg.toFixed(2)}°`],
    ['tilt split', `cable robot ${f.sky.robot_tilt_deg.toFixed(2)}° · rotator ${f.sky.rotator_tilt_deg.toFixed(2)}°`]] : [];
  const items = [['t', f.t_s.toFixed(1) + ' s' + (f.utc ? ' · ' + f.utc : '')], ...sky, ['x, y, z', p.map((q) => q.toFixed(3)).join(', ') + ' m'],
    ['tilt', tilt.toFixed(2) + '°'], ['status', f.status + (f.error ? ': ' + f.error : '')],
    ['frame', f.seq + ' · ' + state.frame_cpu_ms.toFixed(2) + ' ms solve+curves+upload · ' +
      state.draw_cpu_ms.toFixed(2) + ' ms draw']];
  $('pose').replaceChildren(...items.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
  const utc = f.utc ? f.utc : new Date(f.wall_ms || Date.now()).toISOString();
  $('clock').textContent = utc.slice(0, 19).replace('T', ' ') + ' UTC · t = ' + f.t_s.toFixed(1) + ' s';
}
