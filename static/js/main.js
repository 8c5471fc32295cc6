// feedtrack viewer page, the entry point: loads the wasm module (pkg/feedtrack_web.js, built by
// `cargo xtask dist`: the physics and the drawing), picks the mode (live or offline) and the
// backend, wires the modules together and runs the frame loop.
//
//   transport.js  the data source: live WebSocket or the solver in this page, one interface
//   viewer.js     the wgpu canvas, camera input, legend
//   readouts.js   status line, pose panel, cable table
//   controls.js   the header's controls
//   plots.js      uPlot time plots
//   plan.js       observation plan and its timeline
//   export.js     PNG screenshot and CSV download
//   schedule.js   NOW / REPLAY badge, the active schedule's timeline, the measured cabin
//   schedules.js  the Schedules panel: stored schedules, store / activate / deactivate / delete
//   overlay.js    tower and cable numbers, north arrow, scale bar, cabin marker over the view
//   sky.js        the source's pass and the zenith limit (az/el)
//   simulate.js   a simulation (server or this page) and its playback in the view
//   state.js      window.feedtrack, what the page shows (read by the browser tests)
import init, { presets_json, run_bench } from '../pkg/feedtrack_web.js';
import { params, state, NO_SOLUTION_WORDS } from './state.js';
import { probeLive, createTransport } from './transport.js';
import { View } from './viewer.js';
import * as readouts from './readouts.js';
import * as controls from './controls.js';
import { resetPlots, pushPlot, drawPlots } from './plots.js';
import { setupPlan } from './plan.js';
import { setupSchedules, refresh as refreshSchedules } from './schedules.js';
import { setupExport, afterRender } from './export.js';
import { showMode, showMeasured, measuredApplies, nowPass } from './schedule.js';
import { drawOverlay } from './overlay.js';
import { drawSky } from './sky.js';
import { setupSimulation, simActive, simTick, simDeferScenario, simScenarioChanged } from './simulate.js';

const { setError } = readouts;

// The solver bench in this page (same cases as `feedtrack bench`), for tests and the Bench button.
state.runBench = (name, seconds) => JSON.parse(run_bench(name, seconds));

window.addEventListener('error', (e) => setError(e.message || e.error));
window.addEventListener('unhandledrejection', (e) => setError(e.reason && (e.reason.message || e.reason)));

let view = null;               // View: the canvas and the wasm Viewer
let transport = null;          // live or offline, see transport.js
let lastDom = 0;

function onScenario(text) {
  // During a simulation's playback the scene stays the simulated system's: applied after it.
  if (simActive()) {
    simDeferScenario(text);
    return;
  }
  view.viewer.set_scenario(text);
  // The static scene is drawn from the message's `scene` data: nothing is solved here.
  state.scenario_cpu_ms = view.viewer.set_scenario_ms();
  state.static_scene_cpu_ms = view.viewer.static_scene_ms();
  const m = JSON.parse(text);
  state.scenario = m;
  view.showLegend(m);
  controls.showScenario(m);
  readouts.showAssumptions(m);
  resetPlots(m.system.cables.length, view.viewer.tension_limits());
  readouts.buildTable(m.system.cables.length);
  simScenarioChanged();
  // A change of the live run (a schedule activated, deactivated, Now, Replay): the list's
  // states follow at once.
  if (state.mode === 'live' && state.frames > 0) refreshSchedules();
}

/** Back from a playback: the scenario that came meanwhile, or the live plots and table. */
function afterPlayback(pending) {
  if (pending) {
    onScenario(pending);
  } else if (state.scenario) {
    resetPlots(state.scenario.system.cables.length, view.viewer.tension_limits());
    controls.showScenario(state.scenario);
  }
  lastDom = 0;
}

const mean = (m, x) => (m ? 0.95 * m + 0.05 * x : x);

function loop() {
  try {
    const viewer = view.viewer;
    const playing = simActive();
    // During a playback live frames are still taken (and counted) but not drawn; the page's own
    // run (offline) is not solved meanwhile.
    const next = playing && transport.mode !== 'live' ? null : transport.nextFrame();
    let frameMs = 0;
    const f = next && next.text ? JSON.parse(next.text) : null;
    // A measurement that no longer applies is neither said nor drawn (no ghost ring).
    const text = f && f.measured && !measuredApplies(f) ? JSON.stringify({ ...f, measured: undefined }) : next && next.text;
    if (f && viewer.set_frame(text)) {
      frameMs = next.solveMs + viewer.set_frame_ms();
      const fresh = !state.frame || f.t_s !== state.frame.t_s || f.seq !== state.frame.seq;
      state.frame = f;
      state.t_s = f.t_s;
      state.paused = f.paused;
      state.speed = f.speed;
      if (fresh) {
        pushPlot(f);
        // Frames counted as they come (not as drawn): the count stops when the data does.
        if (state.frames === 0) state.first_frame_ms = performance.now();  // since navigation start
        state.frames++;
        state.last_frame_at = performance.now();
        state.last_frame_wall = Date.now();
      }
    }
    if (playing) simTick(viewer);
    const drawMs = viewer.render();
    afterRender(view.canvas);
    if (playing) {
      drawOverlay(viewer, view.canvas.clientWidth, view.canvas.clientHeight, '');
    } else if (state.frame) {
      const f = state.frame;
      drawOverlay(viewer, view.canvas.clientWidth, view.canvas.clientHeight,
        f.cables.length ? '' : (NO_SOLUTION_WORDS[f.status] || f.status));
    }
    if (frameMs > 0) state.frame_cpu_ms = mean(state.frame_cpu_ms, frameMs);
    state.draw_cpu_ms = mean(state.draw_cpu_ms, drawMs);
    readouts.showFrameCount();
    const gpu = viewer.gpu_error();
    if (gpu) setError(gpu);
    const now = performance.now();
    if (playing && now - lastDom > 200) {
      lastDom = now;
      readouts.showStatus();
    } else if (state.frame && now - lastDom > 200) {
      lastDom = now;
      readouts.showAge(now);
      if (transport.retryAt) {
        const s = Math.max(0, (transport.retryAt - now) / 1000);
        readouts.setConn(s > 0 ? `disconnected — retrying in ${s.toFixed(0)} s` : 'connecting…', false);
      }
      if (!state.stale) {
        readouts.showFrame(state.frame);
        controls.showFrame(state.frame, transport.startS());
        showMode(state.frame);
        showMeasured(state.frame);
        readouts.showSourceHead(state.scenario, state.frame);
        // Now mode: the pass of the source the schedule follows (or goes to next).
        const sf = state.frame;
        drawSky(sf.mode === 'now' && state.scenario ? { ...state.scenario, source: nowPass(state.scenario, sf) } : state.scenario, sf);
        drawPlots();
      }
      readouts.showStatus();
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
    view = await View.create(pref);
    Object.defineProperty(state, 'view', { value: view, enumerable: false });
    state.backend = view.viewer.backend();
    readouts.showSetup();
    view.showLegendBar();
    view.setupInput();
    transport = createTransport(state.mode, {
      onScenario,
      onStatus: readouts.setConn,
      onServerError: (detail) => controls.showRefusal(detail),
    }, { token: params.get('token'), preset: params.get('preset') || 'fast-like' });
    Object.defineProperty(state, 'transport', { value: transport, enumerable: false });
    controls.setupControls(JSON.parse(presets_json()), transport);
    setupPlan(transport);
    setupSchedules(state.mode, () => {});
    setupExport(state.mode);
    setupSimulation(transport, view, { leave: afterPlayback });
    transport.start();
    requestAnimationFrame(loop);
  } catch (e) {
    setError(e && (e.message || e));
  }
}

main();
