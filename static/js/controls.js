// The header's controls: scenario and source pickers (kept in step with the scenario every
// viewer gets), RA/Dec tracking, play/pause, speed, the time slider, reset view, the in-page
// bench and the keyboard. They act on the transport, live or offline alike.
import { catalogue_json } from '../pkg/feedtrack_web.js';
import { $, state, hhmmss } from './state.js';
import { note, notice } from './readouts.js';

/** A track request from now for 6 h (the server ends it where the source passes the limit). */
function trackJson(name, ra, dec, startMs = Date.now(), durationS = 6 * 3600) {
  return { type: 'track', source: { ra_deg: ra, dec_deg: dec, name }, start_utc: new Date(startMs).toISOString(),
    duration_s: Math.max(60, Math.floor(durationS)), step_s: 1 };
}

let transportRef = null;
let lastTrack = null;

/** A refused control or scenario (`detail`: the error body's `error`): said, with the next
 * window offered for a source that is not up. */
export function showRefusal(detail) {
  const msg = typeof detail === 'string' ? detail : (detail && detail.message) || String(detail);
  state.refused = detail;
  if (state.scenario) syncMenus(state.scenario);
  const w = detail && detail.next_window;
  if (w && lastTrack) {
    const t = lastTrack;
    const dur = (Date.parse(w.end_utc) - Date.parse(w.start_utc)) / 1000;
    notice('Refused: ' + msg, 'error', {
      label: `Track ${t.name} from ${hhmmss(w.start_utc)} UTC`,
      run: () => startTrack(t.name, t.ra, t.dec, Date.parse(w.start_utc), dur),
    });
  } else {
    notice('Refused: ' + msg, 'error');
  }
}

function startTrack(name, ra, dec, startMs, durationS) {
  lastTrack = { name, ra, dec };
  transportRef.scenario('fast-like', trackJson(name, ra, dec, startMs, durationS));
}

export function setupControls(presets, transport) {
  transportRef = transport;
  const sel = $('preset');
  for (const p of presets) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.name;
    sel.appendChild(o);
  }
  sel.addEventListener('change', () => {
    $('source').value = '';
    if (sel.value === '') transport.startup();
    else transport.scenario(sel.value);
  });
  const src = $('source');
  for (const c of JSON.parse(catalogue_json())) {
    const o = document.createElement('option');
    o.value = JSON.stringify(c);
    o.textContent = c.name;
    o.dataset.name = c.name;
    src.appendChild(o);
  }
  src.addEventListener('change', () => {
    if (!src.value) {
      transport.scenario(sel.value || 'fast-like');
      return;
    }
    const c = JSON.parse(src.value);
    startTrack(c.name, c.ra_deg, c.dec_deg);
  });
  $('track').addEventListener('click', () => {
    const ra = Number($('ra').value), dec = Number($('dec').value);
    if (!($('ra').value && $('dec').value && isFinite(ra) && isFinite(dec) && Math.abs(dec) <= 90)) {
      notice('give RA and Dec in degrees (J2000), Dec within ±90', 'error');
      return;
    }
    const r = ((ra % 360) + 360) % 360;
    startTrack(`RA ${r.toFixed(3)}° Dec ${dec.toFixed(3)}°`, r, dec);
  });
  const togglePlay = () => {
    const paused = state.frame ? state.frame.paused : transport.paused;
    if (paused) transport.resume();
    else transport.pause();
  };
  $('play').addEventListener('click', togglePlay);
  $('speed').addEventListener('change', () => transport.setSpeed(Number($('speed').value)));
  // Now / Replay: only the server has schedules; Now is offered only when one is active
  // (schedule.js's showMode shows each when it applies).
  $('now').addEventListener('click', () => transport.followNow());
  $('replay').addEventListener('click', () => transport.replay());
  // The slider is the time since the trajectory's start, 0 … duration_s.
  $('time').addEventListener('change', () => transport.seek(Number($('time').value) + transport.startS()));
  $('bench').addEventListener('click', () => {
    note('bench running (2 s)…');
    setTimeout(() => {
      const r = state.runBench('fast-like-inverse', 2.0);
      state.bench = r;
      note(`fast-like-inverse in wasm: ${Math.round(r.solves_per_s).toLocaleString('en')} solves/s ` +
        `(${(r.median_ns / 1000).toFixed(2)} µs median) — compare \`feedtrack bench\` natively`);
    }, 30);
  });
  // Keyboard: space play/pause, ←/→ seek (a 60th of the run; shift: a 10th), f follow, r reset.
  document.addEventListener('keydown', (e) => {
    const t = e.target;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT')) return;
    const now = state.frame && state.frame.mode === 'now';
    if (now && (e.key === ' ' || e.key === 'ArrowLeft' || e.key === 'ArrowRight')) {
      e.preventDefault();
      notice('In now mode the clock is the wall clock: press Replay to pause or seek.', 'info');
      return;
    }
    if (e.key === ' ' && !now) {
      e.preventDefault();
      togglePlay();
    } else if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && !now && state.scenario && state.frame) {
      e.preventDefault();
      const step = state.scenario.duration_s / (e.shiftKey ? 10 : 60);
      const start = transport.startS();
      const to = Math.min(start + state.scenario.duration_s, Math.max(start, state.frame.t_s + (e.key === 'ArrowLeft' ? -step : step)));
      transport.seek(to);
    } else if (e.key === 'f') {
      state.follow = state.view.viewer.toggle_follow();
    } else if (e.key === 'r') {
      state.view.viewer.reset_view();
      state.follow = false;
    }
  });
  $('reset-view').addEventListener('click', () => { state.view.viewer.reset_view(); state.follow = false; });
}

/** The slider's range, the menus and the notices for scenario `m` (as every viewer gets it). */
export function showScenario(m) {
  const ts = $('time');
  ts.min = '0';
  ts.max = String(m.duration_s);
  syncMenus(m);
  // A new scenario: the notices of the last one go (they would describe another run).
  notice(m.notices && m.notices.length ? m.notices.join(' · ') : '', 'info');
}

/** The Scenario and Track menus as scenario `m` runs: they always say what runs (also after a
 * refused pick). */
export function syncMenus(m) {
  const sel = $('preset');
  sel.value = m.preset;   // "startup run" is an action, not a state
  const src = $('source');
  for (const o of [...src.options]) if (o.dataset.custom || o.dataset.schedule) o.remove();
  if (!m.source) {
    src.value = '';
  } else {
    const match = [...src.options].find((o) => o.dataset.name === m.source.name);
    if (match) {
      src.value = match.value;
    } else {
      const o = document.createElement('option');
      o.dataset.custom = 'true';
      o.dataset.name = m.source.name;
      o.value = JSON.stringify({ name: m.source.name, ra_deg: m.source.ra_deg, dec_deg: m.source.dec_deg });
      o.textContent = m.source.name;
      src.appendChild(o);
      src.value = o.value;
    }
  }
}

/** The slider, the play button and the speed as in frame `f` (`startS`: the trajectory's start). */
export function showFrame(f, startS) {
  const ts = $('time');
  if (document.activeElement !== ts) ts.value = String(f.t_s - startS);
  $('play').textContent = f.paused ? 'Play' : 'Pause';
  $('play').setAttribute('aria-pressed', String(f.paused));
  $('speed').value = String(f.speed);
  $('csv').disabled = f.mode === 'now';
  $('csv').title = f.mode === 'now'
    ? 'In now mode the shown run is a schedule: its report is GET /api/v1/schedules/{id}, its samples POST /api/v1/plan (Accept: text/csv)'
    : 'Download the whole shown trajectory as CSV (the server\'s columns)';
}
