// The observation-plan panel: an editable request, checked per observation as it is edited
// (is the source within the zenith limit over its whole window?), planned by the transport
// (the server's POST /api/v1/plan live, the wasm planner offline), and its timeline on a UTC
// axis with a now-marker and the warnings marked, listed per item. Each row is also solved
// as soon as it is checked (the same plan request, debounced): its tension and winch speed and,
// live, its predicted feed error from the plan's `simulate` block (the server runs each
// observation's first seconds in closed loop; the page computes nothing of it).
import { catalogue_json, source_pass_json } from '../pkg/feedtrack_web.js';
import { $, state, hhmmss } from './state.js';

const pass = (ra, dec, fromIso, horizonS) => JSON.parse(source_pass_json('fast-like', ra, dec, fromIso, horizonS));

/** Three catalogue sources that are up (or soonest up) from now, half an hour each where their
 * windows allow, one after the other with ten minutes to slew. */
export function defaultPlan(nowMs = Date.now()) {
  const from = new Date(nowMs).toISOString();
  const cands = JSON.parse(catalogue_json()).map((c) => {
    const p = pass(c.ra_deg, c.dec_deg, from, 12 * 3600);
    return { c, w: p.windows.map((w) => [Date.parse(w.start_utc), Date.parse(w.end_utc)]) };
  }).filter((x) => x.w.length).sort((a, b) => a.w[0][0] - b.w[0][0]);
  const obs = [];
  let t = nowMs + 60e3;
  for (const { c, w } of cands) {
    if (obs.length === 3) break;
    const win = w.find(([, b]) => b - Math.max(t, w[0][0]) >= 600e3);
    if (!win) continue;
    const start = Math.max(t, win[0]);
    const dur = Math.min(1800e3, win[1] - start - 5e3);
    if (dur < 600e3) continue;
    obs.push({ source: { ra_deg: c.ra_deg, dec_deg: c.dec_deg, name: c.name },
      start_utc: new Date(Math.ceil(start / 1000) * 1000).toISOString(), duration_s: Math.floor(dur / 1000) });
    t = start + dur + 600e3;
  }
  return { preset: 'fast-like', step_s: 60, observations: obs, simulate: structuredClone(DEFAULT_SIMULATE) };
}

/** The editor's default prediction, sent with every plan (and so stored with a schedule): the
 * first 120 s of each observation in closed loop (kept short: it is solved at every edit), in
 * an assumed 8 m/s gusty wind, the pose measured at 10 Hz with 2 mm noise and 0.1 s late,
 * against the cable stage's 100 mm budget. Editable in the JSON; the note under the rows says
 * what the current block assumes. */
export const DEFAULT_SIMULATE = {
  duration_s: 120,
  cable_model: 'dynamic',
  disturbances: {
    wind: { mean_speed_m_s: 8, direction_deg: 0, turbulence_intensity: 0.15 },
    measurement: { rate_hz: 10, noise_mm: 2, latency_s: 0.1 },
  },
  budget: { feed_error_mm: 100 },
};

const num = (x, d) => (x === undefined || x === null ? d : Number(x));

/** What a plan's `simulate` block assumes, in words (the defaults of POST /simulate filled in
 * as the server fills them), or why nothing is predicted. */
export function simulateNote(plan, mode) {
  const sim = plan && plan.simulate;
  if (!sim) return { on: false, text: 'Predicted feed error: none (the plan\'s JSON has no simulate block).' };
  if (mode === 'offline') {
    return { on: false, text: 'Predicted feed error: not computed in the offline page (the live server\'s POST /plan predicts it: open the live page). The rows show the plan\'s tensions and winch speeds only.' };
  }
  const d = sim.disturbances || {};
  const w = d.wind, m = d.measurement || {};
  const c = sim.control || {};
  const wind = w ? `wind ${num(w.mean_speed_m_s, 0)} m/s from ${num(w.direction_deg, 0)}° (compass; gusts ${Math.round(100 * num(w.turbulence_intensity, 0.15))} %)` : 'no wind';
  const meas = `pose measured at ${num(m.rate_hz, 10)} Hz, ${num(m.noise_mm, 2)} mm noise, ${num(m.latency_s, 0.1)} s late`;
  const ctl = `${c.mode || 'feedback'} control at ${num(c.rate_hz, 10)} Hz`;
  const budget = num(sim.budget && sim.budget.feed_error_mm, 100);
  return {
    on: true,
    seconds: num(sim.duration_s, 600),
    budget,
    text: `Predicted feed error: the first ${num(sim.duration_s, 600)} s of each observation only, simulated in closed loop (${sim.cable_model || 'dynamic'} cables, ${ctl}). Assumed: ${wind}; ${meas}; budget ${budget} mm. Change them in the plan's simulate block (JSON).`,
  };
}

/** Per observation, before running: the source within the zenith limit over its window? */
export function checkPlan(text) {
  let req;
  try {
    req = JSON.parse(text);
  } catch (e) {
    return [{ ok: false, text: 'not JSON: ' + e.message }];
  }
  const obs = Array.isArray(req.observations) ? req.observations : [];
  if (!obs.length) return [{ ok: false, text: 'no observations' }];
  return obs.map((o, i) => {
    const name = (o.source && o.source.name) || `#${i + 1}`;
    const t0 = Date.parse(o.start_utc), d = Number(o.duration_s);
    if (!o.source || !isFinite(o.source.ra_deg) || !isFinite(o.source.dec_deg) || !isFinite(t0) || !(d > 0)) {
      return { ok: false, text: `${i + 1}. ${name}: needs source.ra_deg, source.dec_deg, start_utc and duration_s > 0` };
    }
    let p;
    try {
      p = pass(o.source.ra_deg, o.source.dec_deg, new Date(t0).toISOString(), Math.min(d, 86400));
    } catch (e) {
      return { ok: false, text: `${i + 1}. ${name}: ${e}` };
    }
    const lim = p.zenith_limit_deg;
    const w = p.windows[0];
    const t1 = t0 + d * 1000;
    if (!w || Date.parse(w.start_utc) > t0 + 1000) {
      return { ok: false, text: `${i + 1}. ${name}: beyond ${lim}° of the zenith at its start (${hhmmss(o.start_utc)} UTC)` + (w ? `; up from ${hhmmss(w.start_utc)} UTC` : '') };
    }
    if (Date.parse(w.end_utc) < t1 - 1000) {
      return { ok: false, text: `${i + 1}. ${name}: passes ${lim}° at ${hhmmss(w.end_utc)} UTC, ${Math.round((t1 - Date.parse(w.end_utc)) / 60000)} min before its end` };
    }
    return { ok: true, text: `${i + 1}. ${name}: within ${lim}° of the zenith throughout` };
  });
}

/** The next window (from `fromMs`, within 24 h) in which the source stays within the limit
 * for `durationS`: its start (ms), or null. */
export function nextWindow(ra, dec, fromMs, durationS) {
  let p;
  try {
    p = pass(ra, dec, new Date(fromMs).toISOString(), 24 * 3600);
  } catch (_) {
    return null;
  }
  for (const w of p.windows) {
    const a = Math.max(fromMs, Date.parse(w.start_utc)), b = Date.parse(w.end_utc);
    if (b - a >= durationS * 1000 + 2000) return Math.ceil((a + 1000) / 60e3) * 60e3;
  }
  return null;
}

function showCheck() {
  const list = checkPlan($('plan-request').value);
  state.planCheck = list;
  $('plan-check').replaceChildren(...list.map((c) => Object.assign(document.createElement('li'), {
    className: c.ok ? 'ok' : 'warn', textContent: (c.ok ? '✓ ' : '⚠ ') + c.text,
  })));
  showRowChecks(list);
  showNote();
  solveSoon();
}

function showNote() {
  const n = simulateNote(planOf(), transportRef ? transportRef.mode : '');
  const el = $('plan-sim-note');
  el.textContent = n.text;
  el.dataset.on = String(n.on);
}

// --- Each row solved as soon as it is checked: the plan request, debounced; an answer that
// is not for the JSON shown any more is dropped. ---

let transportRef = null;
let solveTimer = null;
let solveSeq = 0;
/** The latest request asked and its answer (a promise): the rows' solve and "Run plan" share
 * it, so one edit costs one solve; a failure is not kept. */
let asked = { text: null, promise: null };

/** The request as the transport is asked it (offline: without the closed loop, which only
 * the live server's POST /plan runs for the editor). */
function requestText(text) {
  if (!transportRef || transportRef.mode !== 'offline') return text;
  try {
    const p = JSON.parse(text);
    if (p && typeof p === 'object' && p.simulate) {
      delete p.simulate;
      return JSON.stringify(p);
    }
  } catch (_) { /* refused as it is */ }
  return text;
}

function planFor(text) {
  if (asked.text === text) return asked.promise;
  const promise = transportRef.plan(requestText(text));
  asked = { text, promise };
  promise.catch(() => { if (asked.promise === promise) asked = { text: null, promise: null }; });
  return promise;
}

function solveSoon() {
  if (!transportRef) return;
  clearTimeout(solveTimer);
  const text = $('plan-request').value;
  const p = planOf();
  if (!p || !Array.isArray(p.observations) || !p.observations.length) return;
  const sim = simulateNote(p, transportRef.mode);
  for (const r of $('plan-rows').tBodies[0].rows) {
    delete r.dataset.verdict;
    delete r.dataset.feedRmsMm;
    delete r.dataset.feedMaxMm;
    r.cells[6].append(Object.assign(document.createElement('div'), {
      className: 'solved pending',
      textContent: sim.on ? `solving… (feed error: first ${sim.seconds} s in closed loop)` : 'solving…',
    }));
  }
  state.planRowsSolving = true;
  solveTimer = setTimeout(() => solveNow(text), asked.text === text ? 0 : 400);
}

async function solveNow(text) {
  const seq = ++solveSeq;
  let answer = null, error = null;
  try {
    answer = await planFor(text);
  } catch (e) {
    error = e;
  }
  if (seq !== solveSeq || $('plan-request').value !== text) return;
  state.planRowsSolving = false;
  if (error) {
    for (const r of $('plan-rows').tBodies[0].rows) {
      r.cells[6].querySelectorAll('.solved').forEach((e) => e.remove());
      r.cells[6].append(Object.assign(document.createElement('div'), { className: 'solved warn', textContent: '⚠ not solved: ' + String(error.message || error) }));
    }
    return;
  }
  state.planRowsAnswer = answer;
  showSolvedRows(answer);
}

// --- The rows: one observation a row, in step with the JSON (the advanced view). ---

const catalogue = () => (catalogueCache = catalogueCache || JSON.parse(catalogue_json()));
let catalogueCache = null;
const isoOf = (ms) => new Date(ms).toISOString().slice(0, 19).replace('T', ' ');
const msOf = (text) => Date.parse(String(text).trim().replace(' ', 'T') + (/[zZ]|[+-]\d\d:?\d\d$/.test(text) ? '' : 'Z'));

function planOf() {
  try {
    const p = JSON.parse($('plan-request').value);
    return p && typeof p === 'object' && !Array.isArray(p) ? p : null;
  } catch (_) {
    return null;
  }
}

/** The JSON from the rows (every other field of the advanced view kept). */
function writeRows() {
  const p = planOf() || { preset: 'fast-like', step_s: 60 };
  p.observations = [...$('plan-rows').tBodies[0].rows].map((r) => {
    const v = (cls) => r.querySelector('.' + cls).value;
    const cat = catalogue().find((c) => c.name === v('src'));
    const ra = cat ? cat.ra_deg : Number(v('ra')), dec = cat ? cat.dec_deg : Number(v('dec'));
    const name = cat ? cat.name : (v('name').trim() || undefined);
    const start = msOf(v('utc'));
    return { source: { ra_deg: ra, dec_deg: dec, ...(name ? { name } : {}) },
      start_utc: isFinite(start) ? new Date(start).toISOString() : v('utc'), duration_s: Math.round(Number(v('dur')) * 60) };
  });
  $('plan-request').value = JSON.stringify(p, null, 1);
  showCheck();
}

function rowFor(o) {
  const tr = document.createElement('tr');
  const cat = o.source && catalogue().find((c) => c.name === o.source.name && Math.abs(c.ra_deg - o.source.ra_deg) < 1e-6 && Math.abs(c.dec_deg - o.source.dec_deg) < 1e-6);
  const sel = document.createElement('select');
  sel.className = 'src';
  sel.setAttribute('aria-label', 'source');
  sel.append(new Option('RA/Dec:', ''), ...catalogue().map((c) => new Option(c.name, c.name)));
  sel.value = cat ? cat.name : '';
  const input = (cls, value, label) => Object.assign(document.createElement('input'), { className: cls, value: value ?? '', ariaLabel: label });
  const ra = input('ra num', o.source ? o.source.ra_deg : '', 'right ascension, degrees (J2000)');
  const dec = input('dec num', o.source ? o.source.dec_deg : '', 'declination, degrees (J2000)');
  const name = input('name', o.source && !cat ? (o.source.name || '') : '', 'name of the source');
  name.placeholder = 'name';
  const t = msOf(o.start_utc);
  const utc = input('utc', isFinite(t) ? isoOf(t) : (o.start_utc || ''), 'start, UTC (YYYY-MM-DD HH:MM:SS)');
  const dur = input('dur', o.duration_s ? +(o.duration_s / 60).toFixed(2) : '', 'duration, minutes');
  const custom = () => { ra.disabled = dec.disabled = !!sel.value; name.hidden = !!sel.value; };
  custom();
  const del = Object.assign(document.createElement('button'), { type: 'button', textContent: '×', title: 'remove this observation' });
  del.addEventListener('click', () => { tr.remove(); writeRows(); });
  const check = Object.assign(document.createElement('td'), { className: 'check' });
  const td = (...els) => { const c = document.createElement('td'); c.append(...els); return c; };
  tr.append(td(sel, name), td(ra), td(dec), td(utc), td(dur), td(del), check);
  sel.addEventListener('change', () => {
    const c = catalogue().find((x) => x.name === sel.value);
    if (c) { ra.value = c.ra_deg; dec.value = c.dec_deg; }
    custom();
    writeRows();
  });
  for (const el of [ra, dec, name, utc, dur]) el.addEventListener('input', () => { clearTimeout(rowTimer); rowTimer = setTimeout(writeRows, 300); });
  return tr;
}
let rowTimer = null;

/** The rows from the JSON (after an edit of the advanced view, or at start). */
function readRows() {
  const p = planOf();
  if (!p || !Array.isArray(p.observations)) return;
  $('plan-rows').tBodies[0].replaceChildren(...p.observations.map(rowFor));
}

/** Each row's check beside it; an unobservable one gets its next window as a button. */
function showRowChecks(list) {
  const rows = $('plan-rows').tBodies[0].rows;
  const p = planOf();
  const obs = p && Array.isArray(p.observations) ? p.observations : [];
  for (let i = 0; i < rows.length; i++) {
    const cell = rows[i].cells[6];
    const c = list[i];
    cell.className = 'check' + (c && c.ok ? '' : ' warn');
    cell.replaceChildren(c ? (c.ok ? '✓ up throughout' : '⚠ ' + c.text.replace(/^\d+\.\s*[^:]*:\s*/, '')) : '');
    const o = obs[i];
    rows[i].dataset.ok = String(!!(c && c.ok));
    if (c && !c.ok && o && o.source && isFinite(o.source.ra_deg) && isFinite(Date.parse(o.start_utc)) && o.duration_s > 0) {
      const at = nextWindow(o.source.ra_deg, o.source.dec_deg, Date.parse(o.start_utc), o.duration_s);
      rows[i].dataset.suggest = at ? new Date(at).toISOString() : '';
      if (at) {
        const b = Object.assign(document.createElement('button'), { type: 'button', className: 'move', textContent: `move to ${isoOf(at).slice(11, 16)} UTC`,
          title: `the next window in which the source stays within the limit for the whole observation (${isoOf(at)} UTC)` });
        b.addEventListener('click', () => { rows[i].querySelector('.utc').value = isoOf(at); writeRows(); });
        cell.append(' ', b);
      } else {
        cell.append(' (not up long enough in the next 24 h)');
      }
    }
  }
  // The row checks solved: the plan's own report per observation (tension, winch speed).
  state.planRows = [...rows].map((r) => ({ ok: r.dataset.ok === 'true', suggest: r.dataset.suggest || '' }));
}

export function setupPlan(transport) {
  transportRef = transport;
  $('plan-request').value = JSON.stringify(defaultPlan(), null, 1);
  readRows();
  let timer = null;
  $('plan-request').addEventListener('input', () => {
    clearTimeout(timer);
    timer = setTimeout(() => { readRows(); showCheck(); }, 300);
  });
  $('plan-box').addEventListener('toggle', showCheck);
  $('plan-add').addEventListener('click', () => {
    const p = planOf();
    const obs = p && Array.isArray(p.observations) ? p.observations : [];
    const last = obs[obs.length - 1];
    const from = last ? Date.parse(last.start_utc) + 1000 * (last.duration_s || 0) + 600e3 : Date.now() + 60e3;
    const c = catalogue()[0];
    $('plan-rows').tBodies[0].appendChild(rowFor({ source: { ra_deg: c.ra_deg, dec_deg: c.dec_deg, name: c.name }, start_utc: new Date(Math.ceil(from / 60e3) * 60e3).toISOString(), duration_s: 1800 }));
    writeRows();
  });
  $('plan-run').addEventListener('click', () => runPlan(transport));
}

async function runPlan(transport) {
  const text = $('plan-request').value;
  showCheck();
  let answer;
  try {
    answer = await planFor(text);
  } catch (e) {
    // The last plan's timeline goes: it is not this request's.
    state.plan = null;
    $('plan-timeline').replaceChildren();
    const cv = $('plan-axis');
    cv.getContext('2d').clearRect(0, 0, cv.width, cv.height);
    $('plan-warnings').replaceChildren(Object.assign(document.createElement('li'), { textContent: 'refused: ' + String(e.message || e) }));
    return;
  }
  state.plan = answer;
  drawPlan(answer);
  if ($('plan-request').value === text) {
    clearTimeout(solveTimer);
    state.planRowsSolving = false;
    state.planRowsAnswer = answer;
    showSolvedRows(answer);
  }
}

/** An observation's predicted tracking (the plan's `tracking`), in words: RMS and largest
 * feed error and the verdict against the budget; null without a prediction. */
export function trackingText(t) {
  if (!t) return null;
  const s = t.summary;
  if (!s) return { over: true, verdict: 'unsimulated', text: `⚠ feed error not predicted: ${t.unsimulated_reason || 'no closed loop'}` };
  const over = s.verdict === 'over_budget';
  const f = s.feed_error_mm;
  return {
    over, verdict: s.verdict, rms: f.rms, max: f.max,
    text: `${over ? '⚠ ' : ''}feed error, first ${Math.round(t.simulated_s)} s: RMS ${f.rms.toFixed(1)} mm, max ${f.max.toFixed(1)} mm — ${over ? 'OVER' : 'within'} the ${s.budget_mm} mm budget`,
  };
}

/** The solved plan in each observation's row: its highest tension and winch speed, the
 * limits it breaks and its predicted feed error (from the plan's report; nothing is computed
 * here). */
function showSolvedRows(answer) {
  const rows = $('plan-rows').tBodies[0].rows;
  for (const r of rows) r.cells[6].querySelectorAll('.solved').forEach((e) => e.remove());
  for (const it of answer.items) {
    if (it.kind !== 'observation' || !rows[it.index]) continue;
    const tmax = Math.max(...it.cables.map((c) => (c.tension_max_n == null ? -Infinity : c.tension_max_n)));
    const parts = [];
    if (isFinite(tmax)) parts.push(`T ≤ ${(tmax / 1000).toFixed(0)} kN`);
    if (it.max_winch_speed_m_s != null) parts.push(`winch ≤ ${(it.max_winch_speed_m_s * 1000).toFixed(1)} mm/s`);
    // An over-budget feed error is said in words on its own line below.
    const kinds = [...new Set(it.warnings.map((w) => w.kind).filter((k) => k !== 'tracking_budget'))];
    const el = Object.assign(document.createElement('div'), {
      className: 'solved' + (kinds.length ? ' warn' : ''),
      textContent: (kinds.length ? '⚠ ' + kinds.join(', ') + ' · ' : 'solved: ') + parts.join(' · '),
    });
    const cell = rows[it.index].cells[6];
    cell.append(el);
    const tr = trackingText(it.tracking);
    const row = rows[it.index];
    if (tr) {
      cell.append(Object.assign(document.createElement('div'), { className: 'solved tracking' + (tr.over ? ' warn' : ''), textContent: tr.text }));
      row.dataset.verdict = tr.verdict;
      if (tr.rms !== undefined) { row.dataset.feedRmsMm = String(tr.rms); row.dataset.feedMaxMm = String(tr.max); }
    } else {
      delete row.dataset.verdict;
    }
  }
}

const label = (it) => (it.kind === 'slew' || it.name.startsWith(it.kind) ? it.name : `${it.kind} ${it.name}`);

function drawPlan(p) {
  const line = $('plan-timeline');
  const t = (it) => Date.parse(it.start_utc);
  const now = Date.now();
  let t0 = Math.min(...p.items.map(t));
  const t1 = Math.max(...p.items.map((it) => t(it) + 1000 * Math.max(it.duration_s, 1)));
  // A plan that starts soon: the axis begins now, so the now-marker shows how soon.
  if (now < t0 && t0 - now < 0.25 * (t1 - t0)) t0 = now;
  const pct = (x) => (100 * (x - t0) / Math.max(1, t1 - t0));
  const items = p.items.map((it) => {
    const d = document.createElement('div');
    d.className = 'item ' + (it.ok ? it.kind : 'warn');
    d.style.left = pct(t(it)) + '%';
    d.style.width = Math.max(0.3, pct(t(it) + 1000 * Math.max(it.duration_s, 1)) - pct(t(it))) + '%';
    d.title = `${label(it)}: ${hhmmss(it.start_utc)} UTC, ${Math.round(it.duration_s)} s` +
      (it.warnings.length ? ' — ' + it.warnings.map((w) => w.kind).join(', ') : '');
    d.textContent = it.kind === 'slew' ? '→' : it.name;
    for (const w of it.warnings) {
      const m = document.createElement('span');
      m.className = 'mark';
      m.style.left = (100 * Math.min(1, w.t_s / Math.max(it.duration_s, 1))) + '%';
      m.title = `${w.kind} at ${w.utc}: ${w.message}`;
      d.appendChild(m);
    }
    return d;
  });
  if (now >= t0 && now <= t1) {
    const n = document.createElement('div');
    n.className = 'now-marker';
    n.style.left = pct(now) + '%';
    n.title = 'now';
    items.push(n);
  }
  line.replaceChildren(...items);
  drawAxis(t0, t1, now);
  // Warnings grouped per item.
  const withWarnings = p.items.filter((it) => it.warnings.length);
  if (!withWarnings.length) {
    $('plan-warnings').replaceChildren(Object.assign(document.createElement('li'), { className: 'ok', textContent: `no warnings: ${p.items.length} items within every limit` }));
    return;
  }
  $('plan-warnings').replaceChildren(...withWarnings.map((it) => {
    const li = document.createElement('li');
    const b = document.createElement('b');
    b.textContent = `${label(it)} (${hhmmss(it.start_utc)} UTC): ${it.warnings.length} warning${it.warnings.length > 1 ? 's' : ''}`;
    const ul = document.createElement('ul');
    ul.replaceChildren(...it.warnings.map((w) => Object.assign(document.createElement('li'), {
      textContent: `${w.kind} from ${hhmmss(w.utc)} UTC — ${w.message}`,
    })));
    li.append(b, ul);
    return li;
  }));
}

function drawAxis(t0, t1, now) {
  const cv = $('plan-axis');
  cv.width = Math.max(100, cv.clientWidth);
  const ctx = cv.getContext('2d');
  const w = cv.width;
  ctx.clearRect(0, 0, w, cv.height);
  const x = (t) => w * (t - t0) / Math.max(1, t1 - t0);
  ctx.fillStyle = '#aaa';
  ctx.strokeStyle = '#666';
  ctx.font = '10px monospace';
  const nice = [1, 2, 5, 10, 15, 30, 60, 120, 180, 360].map((m) => m * 60e3);
  const step = nice.find((s) => (t1 - t0) / s <= 7) || nice[nice.length - 1];
  for (let t = Math.ceil(t0 / step) * step; t <= t1; t += step) {
    ctx.beginPath(); ctx.moveTo(x(t), 0); ctx.lineTo(x(t), 5); ctx.stroke();
    ctx.fillText(new Date(t).toISOString().slice(11, 16), Math.min(w - 30, Math.max(0, x(t) - 14)), 16);
  }
  ctx.fillText('UTC', w - 24, 23);
  if (now >= t0 && now <= t1) {
    ctx.fillStyle = '#ff4d4d';
    ctx.fillRect(x(now) - 1, 0, 2, 8);
  }
}
