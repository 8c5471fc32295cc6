// The live run's mode and the active schedule: the NOW / REPLAY ×N badge, the source being
// followed and the time to the next item, the schedule's timeline (UTC axis, now-marker), and
// the measured cabin (telemetry) with its deviation and age.
//
// Each track of the schedule is checked once per scenario with the solver's own sky code (the
// wasm `source_pass_json`, as the plan editor checks its rows): where within the item its
// source is beyond the zenith limit. The panel, the header and the timeline say the same from it.
import { source_pass_json } from '../pkg/feedtrack_web.js';
import { $, state, hhmmss, duration, NO_SOLUTION_WORDS } from './state.js';

/** After this many seconds without a measurement the telemetry readout says so. */
export const TELEMETRY_STALE_S = 3;

function span(s) {
  const t = (x) => Date.parse(x);
  const items = s.items || [];
  if (!items.length) return null;
  return [Math.min(...items.map((i) => t(i.start_utc))), Math.max(...items.map((i) => t(i.end_utc)))];
}

const countdown = (ms) => (ms > 0 ? duration(ms) : 'now');
const hhmm = (ms) => new Date(ms).toISOString().slice(11, 16);

/** Items with a source beyond the zenith limit, drawn in the plan editor's warning colour. */
const BEYOND = '#c0408a';

let checked = { id: null, items: [] };

/** One item checked: `beyond` the intervals [ms, ms] of it with its source beyond the limit,
 * `pass` the source's pass (24 h from the item's start, for the sky panel). */
function checkItem(preset, it) {
  const a = Date.parse(it.start_utc), b = Date.parse(it.end_utc);
  const out = { kind: it.kind, source_name: it.source_name, start_ms: a, end_ms: b, beyond: [], ok: true, pass: null };
  if (it.kind !== 'track' || !it.source) return out;
  try {
    const p = JSON.parse(source_pass_json(preset, it.source.ra_deg, it.source.dec_deg, it.start_utc, 24 * 3600));
    p.name = it.source_name;
    out.pass = p;
    out.zenith_limit_deg = p.zenith_limit_deg;
    let t = a;
    for (const w of p.windows) {
      const ws = Date.parse(w.start_utc), we = Date.parse(w.end_utc);
      if (ws >= b) break;
      if (ws > t + 1000) out.beyond.push([t, ws]);
      t = Math.max(t, we);
    }
    if (t < b - 1000) out.beyond.push([t, b]);
  } catch (e) {
    out.error = String(e && e.message || e);
  }
  out.ok = !out.beyond.length && !out.error;
  return out;
}

/** The active schedule's items checked (once per scenario); also in window.feedtrack.timeline. */
export function scheduleItems(scn) {
  const s = scn && scn.schedule;
  if (!s) return [];
  if (checked.id !== scn.scenario_id) {
    checked = { id: scn.scenario_id, items: s.items.map((it) => checkItem(scn.preset, it)) };
    state.timeline = checked.items.map(({ pass, ...rest }) => rest);
  }
  return checked.items;
}

/** What the live run does now in words (now mode): tracking, slewing, idle — or parked, and
 * until when, whenever the frame has no solution. One sentence for the panel and the header. */
export function nowActivity(scn, f) {
  const s = f.schedule || {};
  const name = s.source_name || '';
  if (!f.cables.length) {
    const it = scheduleItems(scn)[s.item_index];
    const now = Date.parse(f.utc);
    if (f.status === 'not_observable' && it) {
      const iv = it.beyond.find(([a, b]) => now >= a - 1000 && now < b) || [now, it.end_ms];
      const end = iv[1] >= it.end_ms - 1000 ? ", the item's end" : '';
      return { parked: true, text: `parked (beyond the zenith limit until ${hhmm(iv[1])} UTC${end})`, name };
    }
    return { parked: true, text: `parked (${NO_SOLUTION_WORDS[f.status] || f.status})`, name };
  }
  const kind = { track: 'tracking', slew: 'slewing to', idle: 'idle — holding; next' }[s.item_kind] || '';
  return { parked: false, text: `${kind} ${name || '—'}`.trim(), name };
}

/** The pass of the source the schedule follows now (or next), for the sky panel. */
export function nowPass(scn, f) {
  const items = scheduleItems(scn);
  const s = f.schedule || {};
  const k = s.item_index === null || s.item_index === undefined ? 0 : s.item_index;
  for (let i = k; i < items.length; i++) if (items[i].pass) return items[i].pass;
  return null;
}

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
  // Now only when a schedule is active (and not already followed), Replay only in now mode.
  $('now').hidden = now || !state.scheduleActive || state.mode !== 'live';
  $('replay').hidden = !now;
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
  const act = nowActivity(state.scenario, f);
  const ns = $('now-source');
  ns.textContent = act.parked ? `${act.text} — ${act.name || 'schedule'}` : act.text;
  ns.dataset.source = s.source_name || '';
  ns.dataset.parked = String(act.parked);
  ns.className = act.parked ? 'big bad' : 'big';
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
  const checks = scheduleItems(state.scenario);
  schedule.items.forEach((it, k) => {
    const a = x(Date.parse(it.start_utc)), b = x(Date.parse(it.end_utc));
    const current = f.schedule && f.schedule.item_index === k && f.schedule.item_kind !== 'idle';
    ctx.fillStyle = it.kind === 'track' ? (current ? '#5cc8ff' : '#2f6f99') : (current ? '#d0d0d0' : '#777');
    ctx.fillRect(a, 6, Math.max(1, b - a), 18);
    // The part of a track with its source beyond the zenith limit (no solution: parked), in
    // the plan editor's warning colour, with a bar over the whole item.
    const c = checks[k];
    if (c && !c.ok) {
      ctx.fillStyle = BEYOND;
      for (const [p, q] of c.beyond) ctx.fillRect(x(p), 6, Math.max(2, x(q) - x(p)), 18);
      ctx.fillRect(a, 2, Math.max(2, b - a), 3);
    }
    if (it.kind === 'track' && b - a > 40) {
      ctx.fillStyle = '#fff';
      ctx.font = '11px sans-serif';
      ctx.fillText((c && !c.ok ? '⚠ ' : '') + it.source_name, a + 3, 19, b - a - 6);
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

/** Whether frame `f`'s measurement applies to what is shown: in now mode always (a silent
 * encoder is an alarm); in a replay only while fresh (the telescope's last measurement says
 * nothing about a replayed scenario once its encoders have stopped reporting). */
export function measuredApplies(f) {
  return !!f.measured && (f.mode === 'now' || f.measured.age_s <= TELEMETRY_STALE_S);
}

/** The measured cabin's readout: deviation, tilt, age; stale after TELEMETRY_STALE_S (now
 * mode), cleared when it no longer applies (replay). */
export function showMeasured(f) {
  const el = $('measured');
  const m = f.measured;
  if (!measuredApplies(f)) {
    el.dataset.state = 'none';
    el.textContent = m ? 'measured: none for this replay (telemetry stopped)' : 'measured: no telemetry received';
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
    + (broken ? ` · MEASURED EQUILIBRIUM NOT FEASIBLE: ${broken}` : '')
    + (f.mode === 'now' ? '' : ' · compared with the replay');
}
