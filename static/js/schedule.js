// The live run's mode and the active schedule: the NOW / REPLAY ×N badge, the source being
// followed and the time to the next item, the schedule's timeline (UTC axis, now-marker), and
// the measured cabin (telemetry) with its deviation and age.
import { $, state, hhmmss, duration } from './state.js';

/** After this many seconds without a measurement the telemetry readout says so. */
export const TELEMETRY_STALE_S = 3;

function span(s) {
  const t = (x) => Date.parse(x);
  const items = s.items || [];
  if (!items.length) return null;
  return [Math.min(...items.map((i) => t(i.start_utc))), Math.max(...items.map((i) => t(i.end_utc)))];
}

const countdown = (ms) => (ms > 0 ? duration(ms) : 'now');

/** The badge, the now panel and the replay controls for frame `f`. */
export function showMode(f) {
  const now = f.mode === 'now';
  const b = $('mode-badge');
  b.dataset.mode = now ? 'now' : 'replay';
  b.className = 'badge ' + (now ? 'now' : 'replay');
  b.textContent = now ? 'NOW' : `REPLAY ×${Number(f.speed).toLocaleString('en')}${f.paused ? ' · paused' : ''}`;
  b.title = now ? 'the live run follows the active schedule at the wall clock (UTC, ×1)'
    : 'a scenario replayed on its own clock: not the telescope now';
  document.body.classList.toggle('now-mode', now);
  for (const id of ['play', 'speed', 'time', 'preset', 'source', 'ra', 'dec', 'track']) {
    const el = $(id);
    if (el.dataset.title0 === undefined) el.dataset.title0 = el.title || '';
    el.disabled = now;
    el.title = now ? 'in now mode the live run follows the schedule: press Replay first' : el.dataset.title0;
  }
  $('now-panel').hidden = !now;
  if (!now) return;
  const s = f.schedule || {};
  // The Track menu names what the schedule follows.
  const src = $('source');
  const name = s.source_name || '';
  let o = [...src.options].find((x) => x.dataset.schedule);
  if (!o) {
    o = document.createElement('option');
    o.dataset.schedule = 'true';
    src.appendChild(o);
  }
  o.dataset.name = name;
  o.value = '__schedule';
  o.textContent = name ? `${name} (schedule)` : 'schedule: idle';
  src.value = '__schedule';
  const kind = { track: 'tracking', slew: 'slewing to', idle: 'idle — holding; next' }[s.item_kind] || '';
  $('now-source').textContent = `${kind} ${s.source_name || '—'}`.trim();
  $('now-source').dataset.source = s.source_name || '';
  $('now-next').textContent = s.next_item_utc
    ? `next item in ${countdown(Date.parse(s.next_item_utc) - Date.parse(f.utc))} (${hhmmss(s.next_item_utc)} UTC)`
    : 'no further item in this schedule';
  drawTimeline(state.scenario && state.scenario.schedule, f);
}

/** The schedule's items on a UTC axis with a now-marker (canvas 2-D). */
export function drawTimeline(schedule, f) {
  const cv = $('schedule-timeline');
  const ctx = cv.getContext('2d');
  const w = cv.width, h = cv.height;
  ctx.clearRect(0, 0, w, h);
  const sp = schedule && span(schedule);
  if (!sp) return;
  const [t0, t1] = sp;
  const x = (t) => 4 + (w - 8) * (t - t0) / Math.max(1, t1 - t0);
  schedule.items.forEach((it, k) => {
    const a = x(Date.parse(it.start_utc)), b = x(Date.parse(it.end_utc));
    const current = f.schedule && f.schedule.item_index === k && f.schedule.item_kind !== 'idle';
    ctx.fillStyle = it.kind === 'track' ? (current ? '#5cc8ff' : '#2f6f99') : (current ? '#d0d0d0' : '#777');
    ctx.fillRect(a, 6, Math.max(1, b - a), 18);
    if (it.kind === 'track' && b - a > 40) {
      ctx.fillStyle = '#fff';
      ctx.font = '11px sans-serif';
      ctx.fillText(it.source_name, a + 3, 19, b - a - 6);
    }
  });
  // UTC axis: four to ten ticks at round minutes.
  ctx.fillStyle = '#aaa';
  ctx.strokeStyle = '#666';
  ctx.font = '10px monospace';
  const nice = [1, 2, 5, 10, 15, 30, 60, 120, 180, 360, 720, 1440].map((m) => m * 60e3);
  const step = nice.find((s) => (t1 - t0) / s <= 8) || nice[nice.length - 1];
  for (let t = Math.ceil(t0 / step) * step; t <= t1; t += step) {
    ctx.beginPath(); ctx.moveTo(x(t), 26); ctx.lineTo(x(t), 31); ctx.stroke();
    ctx.fillText(new Date(t).toISOString().slice(11, 16), x(t) - 14, 42);
  }
  ctx.fillText('UTC', w - 26, 54);
  if (f.utc) {
    const n = Date.parse(f.utc);
    if (n >= t0 && n <= t1) {
      ctx.strokeStyle = '#ff4d4d';
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x(n), 2); ctx.lineTo(x(n), 30); ctx.stroke();
      ctx.lineWidth = 1;
    }
  }
}

/** The measured cabin's readout: deviation, tilt, age; stale after TELEMETRY_STALE_S. */
export function showMeasured(f) {
  const el = $('measured');
  const m = f.measured;
  if (!m) {
    el.dataset.state = 'none';
    el.textContent = 'measured: no telemetry received';
    el.className = 'muted';
    return;
  }
  const stale = m.age_s > TELEMETRY_STALE_S;
  el.dataset.state = stale ? 'stale' : 'fresh';
  el.dataset.deviationMm = String(m.deviation_mm);
  // The measured equilibrium's own verdicts (absent on records from before they were kept).
  const broken = m.feasible === false
    ? [...new Set((m.violations || []).map((v) => v.kind))].join(', ')
    : '';
  el.dataset.feasible = m.feasible === undefined ? 'unknown' : String(m.feasible);
  el.className = stale || broken ? 'bad' : 'ghost';
  el.textContent = (stale
    ? `measured: no telemetry for ${Math.round(m.age_s)} s (last at ${hhmmss(m.utc)} UTC, deviation then ${m.deviation_mm.toFixed(1)} mm)`
    : `measured (ghost ring): deviation ${m.deviation_mm.toFixed(1)} mm · tilt ${m.tilt_deviation_deg.toFixed(4)}° · age ${m.age_s.toFixed(1)} s`)
    + (broken ? ` · MEASURED EQUILIBRIUM NOT FEASIBLE: ${broken}` : '');
}
