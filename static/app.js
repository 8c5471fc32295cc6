// feedtrack viewer page: the DOM around the wgpu canvas. The physics and the drawing are in
// the wasm module (pkg/feedtrack_web.js, built by `cargo xtask dist`); this file wires the
// controls, the live WebSocket (or the offline solver), the readouts and the plots.
import init, { Viewer, OfflineRun, presets_json, catalogue_json, plan_json, legend_gradient, run_bench } from './pkg/feedtrack_web.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const status = $('status');

// Testable state: window.feedtrack mirrors what is shown.
const state = {
  mode: '', backend: '', frames: 0, frame: null, scenario: null, t_s: 0, paused: false, speed: 60,
  // CPU per frame: solve (offline) + curves + upload, and the draw call, ms (running means).
  frame_cpu_ms: 0, draw_cpu_ms: 0, first_frame_ms: null, connection: '', bench: null, error: '',
};
window.feedtrack = state;
// The solver bench in this page (same cases as `feedtrack bench`), for tests and the Bench button.
state.runBench = (name, seconds) => JSON.parse(run_bench(name, seconds));

let viewer = null;
let canvas = $('canvas');
let offline = null;            // OfflineRun in offline mode
let clock = { t0: 0, wall0: performance.now(), speed: 60, paused: false };
let ws = null;
let pendingFrame = null;
let reconnect = { attempts: 0, timer: null };
let wantShot = false;
let lastDom = 0;
const history = [];            // rows for the CSV export
const plot = { t: [], tension: [], length: [], uT: null, uL: null, cables: 0 };

function setError(msg) {
  // Browsers report this benign notice through window.onerror; it is not a failure.
  if (String(msg).includes('ResizeObserver loop')) return;
  if (!state.error) {
    state.error = String(msg);
    status.dataset.error = state.error;
    status.textContent = 'error: ' + state.error;
    console.error(msg);
  }
}
window.addEventListener('error', (e) => setError(e.message || e.error));
window.addEventListener('unhandledrejection', (e) => setError(e.reason && (e.reason.message || e.reason)));

async function probeLive() {
  try {
    const ctl = new AbortController();
    const timer = setTimeout(() => ctl.abort(), 1500);
    const r = await fetch('api/v1/health', { signal: ctl.signal, cache: 'no-store' });
    clearTimeout(timer);
    return r.ok && (await r.json()).status === 'ok';
  } catch (_) {
    return false;
  }
}

async function createViewer(pref) {
  try {
    return await Viewer.create(canvas, pref);
  } catch (e) {
    if (pref === 'webgpu') throw e;       // forced: say so rather than hide it
    // A canvas holds one kind of context: fall back to WebGL2 on a fresh one.
    const fresh = document.createElement('canvas');
    fresh.id = 'canvas';
    fresh.setAttribute('aria-label', canvas.getAttribute('aria-label'));
    canvas.replaceWith(fresh);
    canvas = fresh;
    return await Viewer.create(canvas, 'webgl');
  }
}

function setupCanvas() {
  const fit = () => {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    viewer.resize(w, h, dpr);
  };
  new ResizeObserver(fit).observe(canvas);
  fit();
  let drag = null;
  const touches = new Map();   // two fingers: pinch to zoom
  let pinch = 0;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    touches.set(e.pointerId, [e.clientX, e.clientY]);
    drag = touches.size === 1 ? { x: e.clientX, y: e.clientY, button: e.button } : null;
    pinch = 0;
  });
  canvas.addEventListener('pointermove', (e) => {
    if (touches.has(e.pointerId)) touches.set(e.pointerId, [e.clientX, e.clientY]);
    if (touches.size === 2) {
      const [a, b] = [...touches.values()];
      const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
      if (pinch > 0 && d > 0) viewer.zoom(pinch / d);
      pinch = d;
      return;
    }
    if (!drag) return;
    viewer.drag(e.clientX - drag.x, e.clientY - drag.y, drag.button, canvas.clientHeight);
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  const up = (e) => { touches.delete(e.pointerId); drag = null; pinch = 0; };
  canvas.addEventListener('pointerup', up);
  canvas.addEventListener('pointercancel', up);
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    viewer.zoom(Math.exp(e.deltaY * (e.ctrlKey ? 0.01 : 0.0015)));   // ctrlKey: pinch
  }, { passive: false });
  canvas.addEventListener('dblclick', () => viewer.toggle_follow());
}

// ---------------------------------------------------------------- scenario and readouts

function onScenario(text) {
  viewer.set_scenario(text);
  const m = JSON.parse(text);
  state.scenario = m;
  const [lo, hi] = viewer.tension_range();
  $('legend-lo').textContent = (lo / 1000).toFixed(lo < 1e4 ? 1 : 0) + ' kN';
  $('legend-hi').textContent = (hi / 1000).toFixed(hi < 1e4 ? 1 : 0) + ' kN';
  $('scale-note').textContent = m.system.reflector ? 'grid 50 m · bar 100 m' : 'grid 10 m · bar 20 m';
  const [clo, chi] = viewer.cap_margin_range();
  $('cap-note').textContent = chi > 0
    ? `focal cap: tension margin ${(clo / 1000).toFixed(0)}–${(chi / 1000).toFixed(0)} kN (same colours)` : '';
  const ts = $('time');
  ts.min = String(m.trajectory.type === 'waypoints' || m.trajectory.type === 'samples' ? 0 : 0);
  ts.max = String(m.duration_s);
  const sel = $('preset');
  if (sel.value !== m.preset) sel.value = m.preset;
  $('assumptions').replaceChildren(...(m.assumptions || []).map((a) => {
    const li = document.createElement('li');
    li.textContent = a;
    return li;
  }));
  resetPlots(m.system.cables.length);
  history.length = 0;
  buildTable(m.system.cables.length);
}

function buildTable(n) {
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

function updateDom(f) {
  const rows = $('cables').tBodies[0].rows;
  f.cables.forEach((c, i) => {
    const r = rows[i];
    if (!r) return;
    const v = [c.unstretched_length_m.toFixed(3), (c.length_rate_m_s * 1000).toFixed(2),
      kN(c.tension_body_n), kN(c.tension_anchor_n), kN(c.horizontal_tension_n),
      kN(c.anchor_vertical_force_n), c.anchor_azimuth_deg.toFixed(2), c.within_limits ? 'ok' : 'LIMIT'];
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
  const ts = $('time');
  if (document.activeElement !== ts) ts.value = String(f.t_s - (offline ? offline.start_s() : 0));
  $('play').textContent = f.paused ? 'Play' : 'Pause';
  $('play').setAttribute('aria-pressed', String(f.paused));
  $('speed').value = String(f.speed);
}

// ---------------------------------------------------------------- plots (uPlot)

function resetPlots(n) {
  plot.cables = n;
  plot.t = [];
  plot.tension = Array.from({ length: n }, () => []);
  plot.length = Array.from({ length: n }, () => []);
  for (const u of [plot.uT, plot.uL]) if (u) u.destroy();
  const colors = ['#ff7f0e', '#1f77b4', '#2ca02c', '#d62728', '#9467bd', '#8c564b', '#e377c2', '#17becf'];
  const mk = (el, label, unit) => {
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
  };
  plot.uT = mk($('plot-tension'), 'tension at the anchor', 'kN');
  plot.uL = mk($('plot-length'), 'unstretched length', 'm');
}

function pushPlot(f) {
  if (!f.cables.length) return;
  const last = plot.t.length ? plot.t[plot.t.length - 1] : -Infinity;
  if (f.t_s < last) resetPlots(plot.cables);      // looped or sought back
  else if (f.t_s === last) return;
  plot.t.push(f.t_s);
  f.cables.forEach((c, i) => {
    plot.tension[i].push(c.tension_anchor_n / 1000);
    plot.length[i].push(c.unstretched_length_m);
  });
  const max = 600;
  if (plot.t.length > max) {
    plot.t.shift();
    plot.tension.forEach((s) => s.shift());
    plot.length.forEach((s) => s.shift());
  }
}

function drawPlots() {
  if (!plot.uT) return;
  plot.uT.setData([plot.t, ...plot.tension]);
  plot.uL.setData([plot.t, ...plot.length]);
}

// ---------------------------------------------------------------- live mode

function setConn(text, good) {
  state.connection = text;
  const c = $('conn');
  c.textContent = text;
  c.className = good ? 'good' : 'bad';
}

function token() {
  const t = params.get('token');
  return t ? '?token=' + encodeURIComponent(t) : '';
}

function connect() {
  const url = (location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host +
    location.pathname.replace(/[^/]*$/, '') + 'api/v1/live' + token();
  setConn('connecting…', false);
  ws = new WebSocket(url);
  ws.onopen = () => {
    reconnect.attempts = 0;
    setConn('live', true);
  };
  ws.onmessage = (ev) => {
    const t = ev.data;
    if (t.startsWith('{"type":"frame"')) {
      pendingFrame = t;
      return;
    }
    const m = JSON.parse(t);
    if (m.type === 'scenario') onScenario(t);
    else if (m.type === 'error') $('benchout').textContent = 'server: ' + m.error.message;
  };
  ws.onclose = () => {
    ws = null;
    // Exponential backoff with jitter: 0.5 s, 1 s, 2 s … up to 30 s, ×(0.5…1).
    const base = Math.min(30000, 500 * 2 ** reconnect.attempts++);
    const delay = base * (0.5 + Math.random() / 2);
    setConn('disconnected — retrying in ' + (delay / 1000).toFixed(1) + ' s', false);
    clearTimeout(reconnect.timer);
    reconnect.timer = setTimeout(connect, delay);
  };
}

function send(op) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(op));
}

// ---------------------------------------------------------------- offline mode

function clockNow() {
  return clock.paused ? clock.t0 : clock.t0 + (performance.now() - clock.wall0) / 1000 * clock.speed;
}

function rebase() {
  clock.t0 = clockNow();
  clock.wall0 = performance.now();
}

function trackJson(name, ra, dec) {
  return { type: 'track', source: { ra_deg: ra, dec_deg: dec, name }, start_utc: new Date().toISOString(),
    duration_s: 6 * 3600, step_s: 1 };
}

function startTrack(name, ra, dec) {
  const traj = trackJson(name, ra, dec);
  if (state.mode === 'live') send({ op: 'scenario', preset: 'fast-like', trajectory: traj });
  else startOffline('fast-like', JSON.stringify(traj));
}

function startOffline(preset, trajectory = '') {
  offline = new OfflineRun(preset, trajectory);
  clock = { t0: offline.start_s(), wall0: performance.now(), speed: clock.speed, paused: clock.paused };
  onScenario(offline.scenario_json());
  setConn('offline — the solver runs in this page', true);
}

// ---------------------------------------------------------------- controls

function setupControls(presets) {
  const sel = $('preset');
  for (const p of presets) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.name;
    sel.appendChild(o);
  }
  sel.addEventListener('change', () => {
    $('source').value = '';
    if (state.mode === 'live') send({ op: 'scenario', preset: sel.value });
    else startOffline(sel.value);
  });
  const src = $('source');
  for (const c of JSON.parse(catalogue_json())) {
    const o = document.createElement('option');
    o.value = JSON.stringify(c);
    o.textContent = c.name;
    src.appendChild(o);
  }
  src.addEventListener('change', () => {
    if (!src.value) {
      if (state.mode === 'live') send({ op: 'scenario', preset: sel.value });
      else startOffline(sel.value);
      return;
    }
    const c = JSON.parse(src.value);
    startTrack(c.name, c.ra_deg, c.dec_deg);
  });
  $('track').addEventListener('click', () => {
    const ra = Number($('ra').value), dec = Number($('dec').value);
    if (!($('ra').value && $('dec').value && isFinite(ra) && isFinite(dec) && Math.abs(dec) <= 90)) {
      $('benchout').textContent = 'give RA and Dec in degrees (J2000), Dec within ±90';
      return;
    }
    startTrack(`RA ${ra} Dec ${dec}`, ((ra % 360) + 360) % 360, dec);
  });
  $('play').addEventListener('click', () => {
    const paused = state.frame ? state.frame.paused : clock.paused;
    if (state.mode === 'live') send({ op: paused ? 'resume' : 'pause' });
    else {
      rebase();
      clock.paused = !paused;
    }
  });
  $('speed').addEventListener('change', () => {
    const factor = Number($('speed').value);
    if (state.mode === 'live') send({ op: 'speed', factor });
    else {
      rebase();
      clock.speed = factor;
    }
  });
  $('time').addEventListener('change', () => {
    const t = Number($('time').value) + (offline ? offline.start_s() : 0);
    if (state.mode === 'live') send({ op: 'seek', t_s: t });
    else {
      clock.t0 = t;
      clock.wall0 = performance.now();
    }
  });
  $('shot').addEventListener('click', () => { wantShot = true; });
  $('plan-request').value = JSON.stringify(defaultPlan(), null, 1);
  $('plan-run').addEventListener('click', runPlan);
  $('csv').addEventListener('click', exportCsv);
  $('bench').addEventListener('click', () => {
    $('benchout').textContent = 'bench running (2 s)…';
    setTimeout(() => {
      const r = state.runBench('fast-like-inverse', 2.0);
      state.bench = r;
      $('benchout').textContent = `fast-like-inverse in wasm: ${Math.round(r.solves_per_s).toLocaleString('en')} solves/s ` +
        `(${(r.median_ns / 1000).toFixed(2)} µs median) — compare \`feedtrack bench\` natively`;
    }, 30);
  });
}

// ---------------------------------------------------------------- the plan timeline

function defaultPlan() {
  // Three catalogue sources, half an hour each, an hour apart from now (edit freely).
  const cat = JSON.parse(catalogue_json());
  const pick = ['Crab Nebula (Tau A)', 'Cas A', '3C 286'].map((n) => cat.find((c) => c.name === n)).filter(Boolean);
  const t0 = Date.now();
  return {
    preset: 'fast-like', step_s: 60,
    observations: pick.map((c, i) => ({
      source: { ra_deg: c.ra_deg, dec_deg: c.dec_deg, name: c.name },
      start_utc: new Date(t0 + i * 3600e3).toISOString(), duration_s: 1800,
    })),
  };
}

async function runPlan() {
  const text = $('plan-request').value;
  let answer;
  try {
    if (state.mode === 'live') {
      const r = await fetch('api/v1/plan', { method: 'POST', body: text, headers: { 'Content-Type': 'application/json' } });
      answer = await r.json();
      if (!r.ok) throw new Error(answer.error ? answer.error.message : r.statusText);
    } else {
      answer = JSON.parse(plan_json(text));
    }
  } catch (e) {
    $('plan-warnings').replaceChildren(Object.assign(document.createElement('li'), { textContent: String(e.message || e) }));
    return;
  }
  state.plan = answer;
  drawPlan(answer);
}

function drawPlan(p) {
  const line = $('plan-timeline');
  const total = p.items.reduce((s, it) => s + Math.max(it.duration_s, 1), 0);
  line.replaceChildren(...p.items.map((it) => {
    const d = document.createElement('div');
    d.className = 'item ' + (it.ok ? it.kind : 'warn');
    d.style.flex = String(Math.max(it.duration_s, 1) / total);
    d.title = `${it.kind} ${it.name}: ${it.start_utc}, ${Math.round(it.duration_s)} s` +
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
  }));
  $('plan-warnings').replaceChildren(...p.items.flatMap((it) => it.warnings.map((w) => {
    const li = document.createElement('li');
    li.textContent = `${it.kind} ${it.name}: ${w.kind} from ${w.utc.slice(11, 19)} UTC — ${w.message}`;
    return li;
  })));
}

function download(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

function exportCsv() {
  const head = 't_s,cable,unstretched_length_m,length_rate_m_s,horizontal_tension_n,vertical_force_body_n,anchor_vertical_force_n,anchor_azimuth_deg,tension_body_n,tension_anchor_n,within_limits\n';
  const lines = history.map((r) => r.join(',')).join('\n');
  download('feedtrack-trajectory.csv', new Blob([head + lines + '\n'], { type: 'text/csv' }));
}

function record(f) {
  for (let i = 0; i < f.cables.length; i++) {
    const c = f.cables[i];
    history.push([f.t_s, i + 1, c.unstretched_length_m, c.length_rate_m_s, c.horizontal_tension_n,
      c.vertical_force_body_n, c.anchor_vertical_force_n, c.anchor_azimuth_deg, c.tension_body_n,
      c.tension_anchor_n, c.within_limits]);
  }
  const maxRows = 200000;
  if (history.length > maxRows) history.splice(0, history.length - maxRows);
}

// ---------------------------------------------------------------- the frame loop

function loop() {
  try {
    let text = null;
    let solveMs = 0;
    if (state.mode === 'offline' && offline) {
      const t0 = performance.now();
      text = offline.frame_json(clockNow(), Date.now(), clock.speed, clock.paused);
      solveMs = performance.now() - t0;
    } else if (pendingFrame) {
      text = pendingFrame;
      pendingFrame = null;
    }
    let frameMs = 0;
    if (text && viewer.set_frame(text)) {
      frameMs = solveMs + viewer.set_frame_ms();
      const f = JSON.parse(text);
      const fresh = !state.frame || f.t_s !== state.frame.t_s || f.seq !== state.frame.seq;
      state.frame = f;
      state.t_s = f.t_s;
      state.paused = f.paused;
      state.speed = f.speed;
      if (fresh) {
        pushPlot(f);
        record(f);
      }
    }
    const drawMs = viewer.render();
    if (wantShot) {
      wantShot = false;
      // Right after drawing, in the same task: the canvas still holds the frame.
      canvas.toBlob((b) => b && download('feedtrack.png', b), 'image/png');
    }
    if (state.frames === 0 && state.frame) state.first_frame_ms = performance.now();  // since navigation start
    if (state.frame) state.frames++;
    const mean = (m, x) => (m ? 0.95 * m + 0.05 * x : x);
    if (frameMs > 0) state.frame_cpu_ms = mean(state.frame_cpu_ms, frameMs);
    state.draw_cpu_ms = mean(state.draw_cpu_ms, drawMs);
    status.dataset.frames = String(state.frames);
    const gpu = viewer.gpu_error();
    if (gpu) setError(gpu);
    const now = performance.now();
    if (state.frame && now - lastDom > 200) {
      lastDom = now;
      updateDom(state.frame);
      drawPlots();
      if (!state.error) status.textContent = `${state.backend} · ${state.mode} · ${state.frames} frames`;
    }
  } catch (e) {
    setError(e && (e.message || e));
  }
  requestAnimationFrame(loop);
}

async function main() {
  try {
    await init();
    const forced = params.get('mode');
    state.mode = forced === 'live' || forced === 'offline' ? forced : ((await probeLive()) ? 'live' : 'offline');
    const pref = { webgl: 'webgl', webgl2: 'webgl', webgpu: 'webgpu' }[params.get('backend')] || 'auto';
    viewer = await createViewer(pref);
    state.backend = viewer.backend();
    status.dataset.backend = state.backend;
    status.dataset.mode = state.mode;
    $('legend-bar').style.background = 'linear-gradient(to right, ' + legend_gradient() + ')';
    setupCanvas();
    setupControls(JSON.parse(presets_json()));
    if (state.mode === 'live') connect();
    else startOffline(params.get('preset') || 'fast-like');
    requestAnimationFrame(loop);
  } catch (e) {
    setError(e && (e.message || e));
  }
}

main();
