// What the page shows as text: the status line (with its data-* attributes for the tests), the
// connection line, the header's source and data age, the cabin's pose, the per-cable table,
// the clock, the assumptions and the notices.
import { $, state, cableColor, hhmmss, duration, STALE_MS, NO_SOLUTION_WORDS, compassDeg } from './state.js';
import { nowActivity } from './schedule.js';

const status = $('status');

export function setError(msg) {
  // Browsers report this benign notice through window.onerror; it is not a failure.
  if (String(msg).includes('ResizeObserver loop')) return;
  if (!state.error) {
    state.error = String(msg);
    status.dataset.error = state.error;
    status.textContent = 'error: ' + state.error;
    status.title = state.error;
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
  const playing = !!(state.sim && state.sim.active);
  status.dataset.playback = String(playing);
  if (!state.error) status.textContent = `${state.backend} · ${state.mode}${playing ? ' · SIMULATION PLAYBACK' : ''} · ${state.frames} frames`;
}

export function setConn(text, good) {
  state.connection = text;
  const c = $('conn');
  c.textContent = text;
  c.className = good ? 'good' : 'bad';
}

/** A one-line message under the table (bench results). */
export function note(text) {
  $('benchout').textContent = text;
}

/** A notice under the header: `kind` 'info' or 'error'; `action` {label, run} adds a button. */
export function notice(text, kind = 'info', action = null) {
  const n = $('notice');
  n.hidden = !text;
  n.dataset.kind = kind;
  $('notice-text').textContent = text || '';
  const b = $('notice-action');
  b.hidden = !action;
  b.onclick = action ? () => { notice(''); action.run(); } : null;
  b.textContent = action ? action.label : '';
}
$('notice-close').addEventListener('click', () => notice(''));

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
    const sw = document.createElement('span');
    sw.className = 'sw';
    sw.style.background = cableColor(i);
    tr.cells[0].append(sw, String(i + 1));
    body.appendChild(tr);
  }
}

const kN = (x) => (x / 1000).toFixed(2);

/** Whether frame `f` holds no solution (the cabin is drawn parked). */
export const parked = (f) => !f.cables.length;

/** The cable table, the pose panel and the clock for frame `f`. */
export function showFrame(f) {
  const rows = $('cables').tBodies[0].rows;
  const isParked = parked(f);
  for (let i = 0; i < rows.length; i++) {
    const r = rows[i];
    const c = f.cables[i];
    r.classList.toggle('parked', !c);
    if (!c) {
      for (let k = 1; k < 9; k++) r.cells[k].textContent = '—';
      r.cells[8].textContent = 'parked';
      r.cells[8].className = '';
      continue;
    }
    const v = [c.unstretched_length_m.toFixed(3), (c.length_rate_m_s * 1000).toFixed(2),
      kN(c.tension_body_n), kN(c.tension_anchor_n), kN(c.horizontal_tension_n),
      kN(c.vertical_force_anchor_n), compassDeg(c.anchor_azimuth_deg).toFixed(2), c.within_limits ? 'ok' : 'LIMIT'];
    v.forEach((x, k) => { r.cells[k + 1].textContent = x; });
    r.cells[8].className = c.within_limits ? '' : 'bad';
  }
  const [, x, y] = f.quaternion_wxyz;
  const tilt = Math.acos(Math.max(-1, Math.min(1, 1 - 2 * (x * x + y * y)))) * 180 / Math.PI;
  const p = f.position_m;
  const sky = f.sky ? [['source', `az ${f.sky.azimuth_deg.toFixed(2)}° el ${f.sky.elevation_deg.toFixed(2)}°`],
    ['zenith', `${f.sky.zenith_deg.toFixed(2)}°`],
    ['tilt split', `robot ${f.sky.robot_tilt_deg.toFixed(2)}° · rotator ${f.sky.rotator_tilt_deg.toFixed(2)}°`]] : [];
  const pose = isParked
    ? [['cabin', `PARKED at the home pose — ${NO_SOLUTION_WORDS[f.status] || f.status}; the requested pose is not drawn`]]
    : [['x, y, z', p.map((q) => q.toFixed(3)).join(', ') + ' m'], ['tilt', tilt.toFixed(2) + '°']];
  const items = [['t', f.t_s.toFixed(1) + ' s'], ...(f.utc ? [['utc', f.utc.slice(0, 19).replace('T', ' ')]] : []), ...sky, ...pose,
    ['status', f.status + (f.error ? ': ' + f.error : '')]];
  $('pose').replaceChildren(...items.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    if (k === 'cabin') dd.className = 'bad';
    return [dt, dd];
  }));
  // The instant shown, never confusable with the wall clock: a replay says so.
  const clock = $('clock');
  const replay = f.mode !== 'now';
  const when = f.utc ? f.utc.slice(0, 19).replace('T', ' ') + ' UTC' : `t = ${f.t_s.toFixed(1)} s`;
  const tag = Object.assign(document.createElement('span'), { className: 'tag', textContent: replay ? 'replay instant ' : 'now ' });
  clock.replaceChildren(tag, when);
  clock.dataset.replay = String(replay);
  clock.title = replay ? 'the instant of the replayed scenario (not the wall clock); t = ' + f.t_s.toFixed(1) + ' s'
    : 'the wall clock: the live run follows the active schedule';
  const dbg = $('debug-out');
  dbg.hidden = !$('debug').checked;
  if (!dbg.hidden) {
    dbg.textContent = `frame ${f.seq} · ${state.frame_cpu_ms.toFixed(2)} ms solve+curves+upload · ` +
      `${state.draw_cpu_ms.toFixed(2)} ms draw · first frame ${Math.round(state.first_frame_ms)} ms`;
  }
}

/** The header's source: its name, where it is, and how long until it crosses the zenith limit. */
export function showSourceHead(scn, f) {
  const el = $('source-head');
  let name = '', text = '';
  if (f.mode === 'now') {
    name = (f.schedule && f.schedule.source_name) || '';
    const act = nowActivity(scn, f);
    text = act.parked ? `${act.text}${name ? ' — ' + name : ''}` : (name ? act.text : 'schedule: idle');
  } else if (scn && scn.source) {
    name = scn.source.name;
    text = 'tracking ' + name;
  } else if (scn) {
    text = `${scn.preset}: ${scn.trajectory.type} (the preset's trajectory)`;
  }
  let where = '';
  if (f.sky) {
    where = ` · az ${f.sky.azimuth_deg.toFixed(1)}° el ${f.sky.elevation_deg.toFixed(1)}° · zenith ${f.sky.zenith_deg.toFixed(1)}°`;
    text = text.replace(/^tracking /, '');
    const src = scn && scn.source;
    if (src && f.utc && f.mode !== 'now') {
      const now = Date.parse(f.utc);
      const w = src.windows.find((x) => Date.parse(x.end_utc) >= now);
      if (w && Date.parse(w.start_utc) <= now) {
        where += ` · passes ${src.zenith_limit_deg}° in ${duration(Date.parse(w.end_utc) - now)}`;
      } else if (w) {
        where += ` · beyond ${src.zenith_limit_deg}°: back in ${duration(Date.parse(w.start_utc) - now)}`;
      } else {
        where += ` · beyond ${src.zenith_limit_deg}°`;
      }
      where += ' (replay time)';
    }
  }
  el.dataset.source = name;
  el.textContent = text + where;
  el.title = el.textContent;
}

/** Data age in the header and on every panel; marks the page stale (live) past STALE_MS. */
export function showAge(now) {
  const age = state.last_frame_at === null ? null : now - state.last_frame_at;
  const stale = state.mode === 'live' && (age === null ? state.frames > 0 : age > STALE_MS);
  if (stale && !state.stale) state.stale_since = state.last_frame_wall || Date.now();
  $('wall').textContent = 'wall clock ' + new Date().toISOString().slice(11, 19) + ' UTC';
  state.stale = stale;
  document.body.classList.toggle('stale', stale);
  const el = $('age');
  el.dataset.stale = String(stale);
  const since = state.stale_since ? new Date(state.stale_since).toISOString().slice(11, 19) : '';
  const ageText = age === null ? '' : `${(age / 1000).toFixed(1)} s`;
  el.textContent = stale ? `STALE since ${since} UTC` : (age === null ? '' : `data age ${ageText}`);
  const banner = $('stale-banner');
  banner.hidden = !stale;
  if (stale) banner.textContent = `STALE — no data since ${since} UTC (${Math.round(age / 1000)} s); values shown are not current`;
  for (const a of document.querySelectorAll('.age')) {
    a.textContent = stale ? `stale since ${since} UTC` : (ageText ? `data ${ageText} old` : '');
  }
}

export { hhmmss };
