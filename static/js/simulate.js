// A simulation of the cabin on its cables (the solver's dynamic model), asked for and played
// back in the view: the "Simulation" panel builds the request (a winch step or a gust on the
// scenario's preset, from its home equilibrium; editable), the server computes it (POST
// /api/v1/simulate) or, offline, the same code in this page (OfflineSimulation, in pieces),
// and one playback path plays either answer on its own clock — the simulated cabin and cables
// (the solver's nodes), the commanded equilibrium as a ghost, the plots from the samples. The
// page says everywhere that it is a simulation: the badge, the bar over the view with its own
// transport, the view's violet frame and cabin, "SIMULATED" on every panel. Back to live (or
// Esc) returns to the live run, which went on meanwhile.
//
//   setupSimulation(transport, view, hooks)   hooks: { leave(pendingScenario) }
//   simActive()                               whether a playback is shown
//   simTick(viewer)                           each animation frame while active
//   simDeferScenario(text)                    a scenario message that came during playback
import { OfflineSimulation, inverse_json } from '../pkg/feedtrack_web.js';
import { $, state } from './state.js';
import { notice, showStatus } from './readouts.js';
import { showSimPlots, setPlotMarker } from './plots.js';

/** What the page asks of a simulation at most (the server's own bounds are wider). */
export const MAX_DURATION_S = 120;
export const MIN_OUTPUT_STEP_S = 0.05;
/** Offline: page time given to the solver per slice (the page stays responsive between). */
const SLICE_MS = 40;

const SCENARIOS = {
  winch: {
    label: 'winch step: cable 1 hauled in 0.5 m over 20 s, then held',
    what: 'winch step — cable 1 hauled in 0.5 m over 20 s (t = 2…22 s), then held',
    needsLengths: true,
    request: (preset, pose, L) => ({
      preset, initial_pose: pose, duration_s: 40, output_step_s: 0.1,
      winches: { t_s: [0, 2, 22], unstretched_lengths_m: [L, L, L.map((x, i) => (i === 0 ? x - 0.5 : x))] },
      curves: true, commanded: true,
    }),
  },
  gust: {
    label: 'gust: 20 kN eastward on the cabin for 2 s',
    what: 'gust — 20 kN eastward on the cabin for 2 s (t = 2…4 s), winches held',
    needsLengths: false,
    request: (preset, pose) => ({
      preset, initial_pose: pose, duration_s: 40, output_step_s: 0.1,
      loads: { t_s: [0, 2, 2.25, 4.25, 4.5], force_n: [[0, 0, 0], [0, 0, 0], [20000, 0, 0], [20000, 0, 0], [0, 0, 0]] },
      curves: true, commanded: true,
    }),
  },
  track: {
    label: 'closed loop: a focal arc 0° → 2° in an 8 m/s gusty wind (assumed), feedback at 10 Hz',
    what: 'closed loop — the feed along a focal arc from the zenith to 2° (north) over 60 s, feedback at 10 Hz from a pose measured at 10 Hz, 2 mm noise, 0.1 s late, in an assumed 8 m/s wind from 30° (15 % gusts); budget 100 mm',
    needsLengths: false,
    request: (preset) => ({
      preset, duration_s: 60, output_step_s: 0.2,
      trajectory: { type: 'focal_arc', azimuth_deg: 0, zenith_start_deg: 0, zenith_end_deg: 2, duration_s: 60, step_s: 1 },
      control: { mode: 'feedback', rate_hz: 10 },
      disturbances: {
        wind: { mean_speed_m_s: 8, direction_deg: 30, turbulence_intensity: 0.15, seed: 1 },
        measurement: { rate_hz: 10, noise_mm: 2, latency_s: 0.1, seed: 1 },
      },
      budget: { feed_error_mm: 100 },
      curves: true,
    }),
  },
};

let transportRef = null;
let viewRef = null;
let hooks = {};
let pb = null;            // the playback shown, or null
let job = null;           // the computation under way: { cancel() }
let pendingScenario = null;
const lengthsCache = new Map();
let lastDom = 0;

state.sim = { active: false, status: 'idle' };

const kN = (x) => (x / 1000).toFixed(2);
const fmtS = (t) => t.toFixed(2) + ' s';

/** A refusal in the server's shape: { code, message, field }. */
function refusal(code, message, field) {
  return { code, message, field };
}

function setStatus(text, kind = 'info') {
  const el = $('sim-status');
  el.textContent = text;
  el.dataset.kind = kind;
  state.sim.status_text = text;
}

function showRefused(detail, by) {
  const where = detail.field ? `${detail.field}: ` : '';
  const text = `Refused by ${by}: ${where}${detail.message}${detail.code ? ` (${detail.code})` : ''}`;
  setStatus(text, 'error');
  notice('Simulation ' + text, 'error');
  state.sim.refused = { ...detail, by };
  state.sim.status = 'refused';
}

/** The home pose of the scenario's system as a request pose. */
function homePose(scn) {
  const h = scn && scn.system && scn.system.home_pose;
  if (!h) return null;
  const q = h.orientation && h.orientation.quaternion_wxyz;
  return q ? { position_m: h.position_m, orientation: { quaternion_wxyz: q } } : { position_m: h.position_m };
}

/** The unstretched lengths of the preset's home equilibrium: POST /api/v1/inverse (live) or
 * the same in this page (offline). */
async function homeLengths(preset, pose) {
  const key = preset + JSON.stringify(pose);
  if (lengthsCache.has(key)) return lengthsCache.get(key);
  const body = JSON.stringify({ preset, pose });
  let answer;
  if (transportRef.mode === 'live') {
    const r = await fetch('api/v1/inverse', { method: 'POST', body, headers: { 'Content-Type': 'application/json' } });
    answer = await r.json();
    if (!r.ok) throw answer.error || { message: r.statusText };
  } else {
    try {
      answer = JSON.parse(inverse_json(body));
    } catch (e) {
      throw errorDetail(e);
    }
  }
  const L = answer.cables.map((c) => c.unstretched_length_m);
  lengthsCache.set(key, L);
  return L;
}

/** A thrown wasm error (the error body's JSON) or a plain one, as { code, message, field }. */
function errorDetail(e) {
  const s = String(e && e.message !== undefined ? e.message : e);
  try {
    return JSON.parse(s).error;
  } catch (_) {
    return { code: 'error', message: s };
  }
}

/** Fills the request box for the chosen scenario. */
async function fillRequest() {
  const key = $('sim-scenario').value;
  const sc = SCENARIOS[key];
  if (!sc) return;
  const scn = state.scenario;
  if (!scn) return;
  const pose = homePose(scn);
  if (!pose) {
    setStatus(`${scn.preset} has no home pose: write the request yourself (initial_pose, winches)`, 'error');
    return;
  }
  try {
    const L = sc.needsLengths ? await homeLengths(scn.preset, pose) : null;
    // Another scenario chosen meanwhile: its own fill writes the box.
    if ($('sim-scenario').value !== key) return;
    $('sim-request').value = JSON.stringify(sc.request(scn.preset, pose, L), null, 1);
    $('sim-request').dataset.scenario = key;
    $('sim-request').dataset.edited = 'false';
    setStatus(sc.needsLengths ? `lengths from ${scn.preset}'s home equilibrium (${transportRef.mode === 'live' ? 'POST /api/v1/inverse' : 'solved in this page'})` : '');
  } catch (e) {
    showRefused(e && e.message ? e : { message: String(e) }, transportRef.mode === 'live' ? 'the server (inverse)' : 'the page (inverse)');
  }
}

/** The page's own checks of a request before it is sent (the server checks everything else). */
function checkRequest(text) {
  let req;
  try {
    req = JSON.parse(text);
  } catch (e) {
    return { error: refusal('malformed_json', 'not JSON: ' + e.message, null) };
  }
  if (!req || typeof req !== 'object' || Array.isArray(req)) return { error: refusal('invalid_request', 'the request must be a JSON object', null) };
  const scn = state.scenario;
  if (req.system !== undefined) return { error: refusal('invalid_request', `the viewer plays simulations of the scenario's preset (${scn.preset}): give preset, not system`, 'system') };
  if (req.preset !== scn.preset) return { error: refusal('invalid_request', `the viewer shows ${scn.preset}: simulate preset "${scn.preset}" (or pick that scenario first)`, 'preset') };
  if (!(Number(req.duration_s) > 0) || Number(req.duration_s) > MAX_DURATION_S) {
    return { error: refusal('invalid_request', `must be > 0 and at most ${MAX_DURATION_S} s in the viewer (longer runs: feedtrack solve simulate)`, 'duration_s') };
  }
  if (!(Number(req.output_step_s) >= MIN_OUTPUT_STEP_S)) {
    return { error: refusal('invalid_request', `must be at least ${MIN_OUTPUT_STEP_S} s in the viewer`, 'output_step_s') };
  }
  if (req.curves !== true) return { error: refusal('invalid_request', 'the viewer draws the cables from their nodes: needs curves: true', 'curves') };
  return { req };
}

/** Runs `req` where the page's mode says; resolves to the answer's text, or throws a detail. */
async function compute(req, progress) {
  const body = JSON.stringify(req);
  if (transportRef.mode === 'live') {
    const ctl = new AbortController();
    job = { cancel: () => ctl.abort() };
    const r = await fetch('api/v1/simulate', { method: 'POST', body, signal: ctl.signal, headers: { 'Content-Type': 'application/json' } });
    if (!r.ok) {
      const text = await r.text();
      let d;
      try { d = JSON.parse(text).error; } catch (_) { d = { code: String(r.status), message: text || r.statusText }; }
      throw d;
    }
    // Streamed: count the samples as they come.
    const reader = r.body.getReader();
    const dec = new TextDecoder();
    const parts = [];
    let samples = 0;
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      const s = dec.decode(value, { stream: true });
      parts.push(s);
      samples += (s.match(/"t_s":/g) || []).length;
      progress(samples);
    }
    parts.push(dec.decode());
    return parts.join('');
  }
  let sim;
  try {
    sim = new OfflineSimulation(body);
  } catch (e) {
    throw errorDetail(e);
  }
  let cancelled = false;
  job = { cancel: () => { cancelled = true; } };
  for (;;) {
    const done = sim.advance(SLICE_MS);
    progress(sim.samples_done(), sim.samples_total());
    if (done) break;
    await new Promise((ok) => setTimeout(ok, 0));
    if (cancelled) {
      sim.free();
      throw { code: 'cancelled', message: 'cancelled' };
    }
  }
  const text = sim.answer_json();
  sim.free();
  return text;
}

/** Simulate: check, compute (retrying without `commanded` where the server does not know it
 * yet), then play. */
async function run() {
  if (job) {
    job.cancel();
    return;
  }
  const checked = checkRequest($('sim-request').value);
  if (checked.error) {
    showRefused(checked.error, 'the viewer');
    return;
  }
  let req = checked.req;
  const expected = Math.floor(req.duration_s / req.output_step_s * (1 + 1e-12)) + 1;
  const by = transportRef.mode === 'live' ? 'the server' : "the page's solver";
  const where = transportRef.mode === 'live' ? 'on the server' : 'in this page (no server)';
  const t0 = performance.now();
  state.sim.status = 'computing';
  state.sim.refused = null;
  $('sim-run').textContent = 'Cancel';
  notice('');
  const progress = (k, total = expected) => setStatus(`computing ${where}… ${k} of ${total} samples (${((performance.now() - t0) / 1000).toFixed(1)} s)`);
  progress(0);
  let text = null;
  let commandedRefused = false;
  try {
    try {
      text = await compute(req, progress);
    } catch (d) {
      // A server from before the `commanded` flag refuses it by name: ask again without.
      if (req.commanded !== undefined && d && d.field === 'commanded' && d.code === 'invalid_request') {
        commandedRefused = true;
        req = { ...req };
        delete req.commanded;
        text = await compute(req, progress);
      } else {
        throw d;
      }
    }
  } catch (d) {
    job = null;
    $('sim-run').textContent = 'Simulate';
    if (d && (d.name === 'AbortError' || d.code === 'cancelled')) {
      setStatus('cancelled');
      state.sim.status = 'idle';
      return;
    }
    showRefused(d && d.message ? d : { message: String(d) }, by);
    return;
  }
  job = null;
  $('sim-run').textContent = 'Simulate';
  const ms = performance.now() - t0;
  let answer;
  try {
    answer = JSON.parse(text);
    if (!answer.samples || !answer.samples.length) throw new Error(answer.error ? answer.error.message : 'no samples');
  } catch (e) {
    showRefused({ code: 'bad_answer', message: String(e.message || e) }, by);
    return;
  }
  start(text, answer, req, {
    source: transportRef.mode === 'live' ? 'server' : 'page', ms, commandedRefused,
    what: (SCENARIOS[$('sim-request').dataset.scenario] || {}).what || 'custom request',
    edited: $('sim-request').dataset.edited === 'true',
  });
}

/** Starts playing `answer` (its JSON `text`): the one playback path of live and offline. */
function start(text, answer, req, meta) {
  const viewer = viewRef.viewer;
  try {
    viewer.load_simulation(text);
  } catch (e) {
    showRefused({ code: 'bad_answer', message: String(e.message || e) }, 'the viewer');
    return;
  }
  const samples = answer.samples;
  const n = samples[0].cables.length;
  const times = samples.map((s) => s.t_s);
  // A closed loop (a `trajectory`): its samples' `control` — the ghost is the commanded pose,
  // the plots the feed error against the budget and the winches' corrections.
  const loop = samples.filter((s) => s.control).length;
  const withCommanded = loop || samples.filter((s) => s.commanded).length;
  const asked = loop > 0 || req.commanded === true || withCommanded > 0;
  pb = {
    answer, req, meta, times, n, index: -1, shownAt: 0,
    duration: times[times.length - 1],
    clock: { t0: 0, wall0: performance.now(), speed: Number($('sim-speed').value) || 1, paused: false },
    ghost: $('sim-ghost').checked,
    asked, withCommanded, scenarioPreset: state.scenario.preset,
    start: answer.start ? answer.start.position_m : samples[0].pose.position_m,
  };
  // The plots: the whole run, per cable, and the cabin's offset.
  const p = (s) => s.pose.position_m;
  const ref = (s) => (withCommanded && s.commanded ? s.commanded.position_m : (withCommanded ? null : pb.start));
  const offset = ['x (east)', 'y (north)', 'z (up)'].map((label, i) => ({
    label, data: samples.map((s) => { const r = ref(s); return r ? 1000 * (p(s)[i] - r[i]) : null; }),
  }));
  const tension = Array.from({ length: n }, (_, i) => samples.map((s) => s.cables[i].tension_body_n / 1000));
  const tracking = (answer.summary || {}).tracking;
  pb.loop = loop > 0;
  if (loop) {
    const budget = tracking ? tracking.budget_mm : (req.budget && req.budget.feed_error_mm) || 100;
    pb.budget = budget;
    showSimPlots({
      t: times,
      tension,
      length: Array.from({ length: n }, (_, i) => samples.map((s) => (s.control ? 1000 * s.control.winches[i].correction_m : null))),
      lengthPlot: { title: 'SIMULATED winch correction (feedback)', unit: 'mm', fmt: (v) => v.toFixed(1), minSpan: 2 },
      offset: [{ label: 'feed error', data: samples.map((s) => (s.control ? s.control.feed_error_mm : null)) }],
      offsetTitle: 'SIMULATED feed error (from the commanded pose)',
      offsetLines: () => [[budget, `budget ${budget} mm`]],
    });
  } else {
    showSimPlots({
      t: times,
      tension,
      length: Array.from({ length: n }, (_, i) => samples.map((s) => s.cables[i].unstretched_length_m)),
      offset,
      offsetTitle: withCommanded ? 'SIMULATED cabin − commanded equilibrium' : 'SIMULATED cabin − its start',
    });
  }
  document.body.classList.add('playback');
  $('sim-bar').hidden = false;
  $('sim-badge').hidden = false;
  $('sim-leave').hidden = false;
  $('sim-time').max = String(pb.duration);
  $('sim-what').textContent = `${pb.scenarioPreset}: ${meta.what}${meta.edited ? ' (edited)' : ''}`;
  const note = [];
  const summary = answer.summary || {};
  if (answer.error) note.push(`the run stopped early: ${answer.error.message}`);
  if (summary.warnings && summary.warnings.length) note.push(`limits broken: ${summary.warnings.join('; ')}`);
  if (meta.commandedRefused) note.push(`${meta.source === 'server' ? 'this server' : "this page's solver"} does not compute the commanded equilibrium yet: no ghost`);
  else if (!asked) note.push('no commanded equilibrium asked for: no ghost');
  else if (!withCommanded) note.push('the answer carries no commanded equilibrium: no ghost');
  else if (withCommanded < samples.length) note.push(`commanded equilibrium not found at ${samples.length - withCommanded} of ${samples.length} samples (no ghost there)`);
  $('sim-note').textContent = note.join(' · ');
  $('sim-note').hidden = !note.length;
  $('sim-ghost-key').hidden = !withCommanded;
  $('sim-ghost-what').textContent = loop ? "commanded pose (the trajectory's; ghost)" : 'commanded equilibrium (ghost)';
  $('sim-ghost').parentElement.title = loop ? "the commanded pose: where the trajectory wants the cabin at this instant (the feed error is the cabin's distance from it)"
    : "the commanded equilibrium: the catenary model's static equilibrium for the commanded lengths";
  if (loop && tracking) {
    const f = tracking.feed_error_mm;
    note.unshift(`feed error RMS ${f.rms.toFixed(1)} mm, max ${f.max.toFixed(1)} mm — ${tracking.verdict === 'over_budget' ? 'OVER' : 'within'} the ${tracking.budget_mm} mm budget`);
    $('sim-note').textContent = note.join(' · ');
    $('sim-note').hidden = false;
    $('sim-note').dataset.verdict = tracking.verdict;
  } else {
    delete $('sim-note').dataset.verdict;
  }
  $('sim-ghost').disabled = !withCommanded;
  const model = answer.model || {};
  const how = meta.source === 'file' ? `played from ${meta.what}`
    : `computed ${meta.source === 'server' ? 'on the server' : 'in this page'} in ${(meta.ms / 1000).toFixed(2)} s`;
  setStatus(`${samples.length} samples over ${fmtS(pb.duration)}, ${how}` +
    (model.segments ? ` · ${model.segments.reduce((a, b) => a + b, 0)} segments` : '') +
    (summary.steps ? ` · ${summary.steps} steps` : '') +
    (summary.max_displacement_m !== undefined ? ` · cabin moved up to ${(summary.max_displacement_m * 1000).toFixed(0)} mm` : ''));
  Object.assign(state.sim, {
    active: true, status: 'playing', source: meta.source, count: samples.length, duration_s: pb.duration,
    commanded_asked: asked, commanded_supported: asked && !meta.commandedRefused, commanded_samples: withCommanded,
    computed_ms: meta.ms, request: req, summary, error: answer.error || null, start_m: pb.start,
    closed_loop: loop > 0, loop_samples: loop,
  });
  disableLive(true);
  $('clock').dataset.replay = 'sim';
  $('age').textContent = '';
  // The first sample (drawn by load_simulation) in every readout now, not at the next frame.
  pb.index = 0;
  pb.shownAt = performance.now();
  showSample(0);
  showStatus();
  // Come near the cabin: its motion is centimetres to decimetres. The simulated pose first.
  viewer.focus_cabin(7);
  state.follow = true;
  document.querySelector('aside').scrollTop = 0;
}

/** The live run's controls do nothing to a playback: disabled, and say why. */
function disableLive(on) {
  for (const id of ['play', 'speed', 'time', 'preset', 'source', 'ra', 'dec', 'track', 'now', 'replay', 'csv']) {
    const el = $(id);
    if (on) {
      if (el.dataset.simDisabled !== undefined) continue;   // a playback replaced by another
      el.dataset.simDisabled = String(el.disabled);
      el.dataset.simTitle = el.title || '';
      el.disabled = true;
      el.title = 'simulation playback: the live controls come back with "Back to live"';
    } else if (el.dataset.simDisabled !== undefined) {
      el.disabled = el.dataset.simDisabled === 'true';
      el.title = el.dataset.simTitle;
      delete el.dataset.simDisabled;
      delete el.dataset.simTitle;
    }
  }
}

/** Leaves the playback: back to the live run (which went on meanwhile). */
export function leave() {
  if (!pb) return;
  pb = null;
  viewRef.viewer.leave_simulation();
  document.body.classList.remove('playback');
  $('sim-bar').hidden = true;
  $('sim-badge').hidden = true;
  $('sim-leave').hidden = true;
  disableLive(false);
  Object.assign(state.sim, { active: false, status: 'idle', index: null });
  showStatus();
  const text = pendingScenario;
  pendingScenario = null;
  if (hooks.leave) hooks.leave(text);
}

export const simActive = () => pb !== null;

/** A scenario message that came during playback: applied when it ends. */
export function simDeferScenario(text) {
  pendingScenario = text;
}

function now() {
  const c = pb.clock;
  return c.paused ? c.t0 : c.t0 + (performance.now() - c.wall0) / 1000 * c.speed;
}

function rebase() {
  pb.clock.t0 = Math.min(now(), pb.duration);
  pb.clock.wall0 = performance.now();
}

function togglePlay() {
  if (!pb) return;
  rebase();
  if (pb.clock.paused && pb.clock.t0 >= pb.duration) pb.clock.t0 = 0;   // at the end: from the start
  pb.clock.paused = !pb.clock.paused;
  pb.index = -1;
}

function seek(t) {
  if (!pb) return;
  pb.clock.t0 = Math.max(0, Math.min(pb.duration, t));
  pb.clock.wall0 = performance.now();
  pb.index = -1;
}

/** The sample at or before `t` (samples are shown as computed, never interpolated). */
function indexAt(t) {
  const ts = pb.times;
  let lo = 0, hi = ts.length - 1;
  if (t >= ts[hi]) return hi;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (ts[mid] <= t + 1e-9) lo = mid; else hi = mid - 1;
  }
  return lo;
}

/** Each animation frame while a playback is shown: the sample of the clock, drawn. */
export function simTick(viewer) {
  if (!pb) return;
  let t = now();
  if (t >= pb.duration && !pb.clock.paused) {
    pb.clock.t0 = pb.duration;
    pb.clock.paused = true;
    t = pb.duration;
  }
  const k = indexAt(t);
  const ghost = $('sim-ghost').checked;
  const nowMs = performance.now();
  if (k !== pb.index || ghost !== pb.ghost) {
    viewer.show_sim_sample(k, ghost);
    pb.index = k;
    pb.ghost = ghost;
    // The readouts follow the drawn sample, at most ten times a second while playing.
    if (pb.clock.paused || nowMs - pb.shownAt > 100) {
      pb.shownAt = nowMs;
      showSample(k);
    } else {
      pb.dirty = true;
    }
  } else if (pb.dirty && nowMs - pb.shownAt > 100) {
    pb.shownAt = nowMs;
    pb.dirty = false;
    showSample(pb.index);
  }
}

const sub = (a, b) => a.map((x, i) => x - b[i]);
const norm = (v) => Math.hypot(...v);

/** The readouts for sample `k`: the bar, the pose panel, the table, the clock, the plots' line. */
function showSample(k) {
  const s = pb.answer.samples[k];
  const c = pb.clock;
  const ts = $('sim-time');
  if (document.activeElement !== ts) ts.value = String(s.t_s);
  $('sim-play').textContent = c.paused ? 'Play' : 'Pause';
  $('sim-play').setAttribute('aria-pressed', String(c.paused));
  $('sim-clock').textContent = `t = ${s.t_s.toFixed(2)} s of ${pb.duration.toFixed(2)} s · sample ${k + 1} of ${pb.times.length}`;
  const p = s.pose.position_m;
  const fromStart = sub(p, pb.start);
  const q = s.pose.orientation.quaternion_wxyz;
  const tilt = Math.acos(Math.max(-1, Math.min(1, 1 - 2 * (q[1] * q[1] + q[2] * q[2])))) * 180 / Math.PI;
  // The ghost's pose: a closed loop's commanded pose (the trajectory's), else the commanded
  // equilibrium.
  const cmd = s.control ? s.control.commanded_pose.position_m : s.commanded ? s.commanded.position_m : null;
  const mm = (v) => v.map((x) => (1000 * x).toFixed(1)).join(', ') + ' mm';
  const items = [
    ['t', `${s.t_s.toFixed(2)} s (simulated)`],
    ['x, y, z', p.map((x) => x.toFixed(4)).join(', ') + ' m'],
    ['from start', mm(fromStart)],
    [s.control ? '− commanded pose' : 'commanded', cmd ? `${mm(sub(p, cmd))} (|Δ| ${(1000 * norm(sub(p, cmd))).toFixed(1)} mm)` : (pb.withCommanded ? 'not found at this instant' : 'not in this answer')],
    ...(s.control ? [['feed error', `${s.control.feed_error_mm.toFixed(1)} mm (budget ${pb.budget} mm)`]] : []),
    ['speed', `${(1000 * norm(s.velocity_m_s)).toFixed(1)} mm/s`],
    ['tilt', tilt.toFixed(4) + '°'],
    ['status', 'simulation sample'],
  ];
  $('pose').replaceChildren(...items.flatMap(([key, v]) => {
    const dt = document.createElement('dt'); dt.textContent = key;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
  const rows = $('cables').tBodies[0].rows;
  const lims = (state.scenario.system.cables || []).map((x) => x.tension_limits_n);
  for (let i = 0; i < rows.length; i++) {
    const r = rows[i];
    const cb = s.cables[i];
    r.classList.remove('parked');
    if (!cb) continue;
    const lim = lims[i];
    const lo = Math.min(cb.tension_body_n, cb.tension_anchor_n), hi = Math.max(cb.tension_body_n, cb.tension_anchor_n);
    const bad = lo <= 0 ? 'SLACK' : (lim && (lo < lim[0] || hi > lim[1]) ? 'LIMIT' : '');
    const v = [cb.unstretched_length_m.toFixed(3), '—', kN(cb.tension_body_n), kN(cb.tension_anchor_n), '—', '—', '—', bad || 'ok'];
    v.forEach((x, j) => { r.cells[j + 1].textContent = x; });
    r.cells[8].className = bad ? 'bad' : '';
  }
  const clock = $('clock');
  const tag = Object.assign(document.createElement('span'), { className: 'tag sim', textContent: 'SIMULATION ' });
  clock.replaceChildren(tag, `t = ${s.t_s.toFixed(2)} s`);
  clock.title = 'the simulated time of the playback (not the wall clock, not the live run)';
  const head = $('source-head');
  head.textContent = `simulation of ${pb.scenarioPreset}: ${pb.meta.what}`;
  head.dataset.source = '';
  head.title = head.textContent;
  setPlotMarker(s.t_s, k);
  Object.assign(state.sim, {
    index: k, t_s: s.t_s, paused: c.paused, speed: c.speed, ghost: pb.ghost,
    position_m: p, commanded_m: cmd, ghost_drawn: !!(cmd && pb.ghost),
  });
}

/** Plays an answer given as JSON text: a file saved from `feedtrack solve simulate` (of the
 * scenario's preset, with curves), or a test's. */
export function playText(text, what) {
  let answer;
  try {
    answer = JSON.parse(text);
    if (!answer.samples || !answer.samples.length) throw new Error(answer.error ? answer.error.message : 'no samples');
  } catch (e) {
    showRefused({ code: 'bad_answer', message: 'not a simulation answer: ' + (e.message || e) }, 'the viewer');
    return;
  }
  start(text, answer, {}, { source: 'file', ms: 0, commandedRefused: false, what, edited: false });
}

/** The current sample (for the screenshot's strip), or null. */
export function simSample() {
  return pb && pb.index >= 0 ? pb.answer.samples[pb.index] : null;
}

export function setupSimulation(transport, view, h) {
  transportRef = transport;
  viewRef = view;
  hooks = h || {};
  const sel = $('sim-scenario');
  for (const [key, sc] of Object.entries(SCENARIOS)) {
    const o = document.createElement('option');
    o.value = key;
    o.textContent = sc.label;
    sel.appendChild(o);
  }
  sel.addEventListener('change', () => fillRequest());
  $('sim-request').addEventListener('input', () => { $('sim-request').dataset.edited = 'true'; });
  $('sim-box').addEventListener('toggle', () => { if ($('sim-box').open && !$('sim-request').value) fillRequest(); });
  $('sim-open').addEventListener('click', () => {
    const box = $('sim-box');
    box.open = true;
    if (!$('sim-request').value) fillRequest();
    box.scrollIntoView({ block: 'nearest' });
  });
  $('sim-run').addEventListener('click', () => run().catch((e) => showRefused({ message: String(e && e.message || e) }, 'the page')));
  $('sim-leave').addEventListener('click', leave);
  $('sim-back').addEventListener('click', leave);
  $('sim-play').addEventListener('click', togglePlay);
  $('sim-time').addEventListener('input', () => seek(Number($('sim-time').value)));
  $('sim-speed').addEventListener('change', () => {
    if (!pb) return;
    rebase();
    pb.clock.speed = Number($('sim-speed').value);
    pb.index = -1;
  });
  $('sim-ghost').addEventListener('change', () => { if (pb) pb.index = -1; });
  // Keys during a playback act on it (before the live run's keys): space, ←/→, Esc.
  document.addEventListener('keydown', (e) => {
    if (!pb) return;
    const t = e.target;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT')) return;
    if (e.key === ' ') {
      togglePlay();
    } else if (e.key === 'ArrowLeft' || e.key === 'ArrowRight') {
      const step = pb.duration / (e.shiftKey ? 10 : 60);
      rebase();
      seek(pb.clock.t0 + (e.key === 'ArrowLeft' ? -step : step));
    } else if (e.key === 'Escape') {
      leave();
    } else {
      return;
    }
    e.preventDefault();
    e.stopPropagation();
  }, true);
  $('sim-file').addEventListener('change', async () => {
    const f = $('sim-file').files[0];
    if (!f) return;
    playText(await f.text(), `file ${f.name}`);
    $('sim-file').value = '';
  });
  // For tests: play an answer's text; the answer played.
  state.simPlayText = playText;
  state.simAnswer = () => (pb ? pb.answer : null);
}

/** The scenario changed (not during a playback): the request is rebuilt for it, unless edited. */
export function simScenarioChanged() {
  if ($('sim-request').dataset.edited === 'true') return;
  $('sim-request').value = '';
  if ($('sim-box').open) fillRequest();
}

