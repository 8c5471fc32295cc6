// The header's controls: scenario and source pickers, RA/Dec tracking, play/pause, speed, the
// time slider and the in-page bench. They act on the transport, live or offline alike.
import { catalogue_json } from '../pkg/feedtrack_web.js';
import { $, state } from './state.js';
import { note } from './readouts.js';

function trackJson(name, ra, dec) {
  return { type: 'track', source: { ra_deg: ra, dec_deg: dec, name }, start_utc: new Date().toISOString(),
    duration_s: 6 * 3600, step_s: 1 };
}

export function setupControls(presets, transport) {
  const sel = $('preset');
  for (const p of presets) {
    const o = document.createElement('option');
    o.value = p.name;
    o.textContent = p.name;
    sel.appendChild(o);
  }
  sel.addEventListener('change', () => {
    $('source').value = '';
    transport.scenario(sel.value);
  });
  const src = $('source');
  for (const c of JSON.parse(catalogue_json())) {
    const o = document.createElement('option');
    o.value = JSON.stringify(c);
    o.textContent = c.name;
    src.appendChild(o);
  }
  const startTrack = (name, ra, dec) => transport.scenario('fast-like', trackJson(name, ra, dec));
  src.addEventListener('change', () => {
    if (!src.value) {
      transport.scenario(sel.value);
      return;
    }
    const c = JSON.parse(src.value);
    startTrack(c.name, c.ra_deg, c.dec_deg);
  });
  $('track').addEventListener('click', () => {
    const ra = Number($('ra').value), dec = Number($('dec').value);
    if (!($('ra').value && $('dec').value && isFinite(ra) && isFinite(dec) && Math.abs(dec) <= 90)) {
      note('give RA and Dec in degrees (J2000), Dec within ±90');
      return;
    }
    startTrack(`RA ${ra} Dec ${dec}`, ((ra % 360) + 360) % 360, dec);
  });
  $('play').addEventListener('click', () => {
    const paused = state.frame ? state.frame.paused : transport.paused;
    if (paused) transport.resume();
    else transport.pause();
  });
  $('speed').addEventListener('change', () => transport.setSpeed(Number($('speed').value)));
  // Now / Replay: only the server has schedules.
  for (const id of ['now', 'replay']) $(id).hidden = transport.mode !== 'live';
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
}

/** The slider's range and the picked preset for scenario `m`. */
export function showScenario(m) {
  const ts = $('time');
  ts.min = '0';
  ts.max = String(m.duration_s);
  const sel = $('preset');
  if (sel.value !== m.preset) sel.value = m.preset;
}

/** The slider, the play button and the speed as in frame `f` (`startS`: the trajectory's start). */
export function showFrame(f, startS) {
  const ts = $('time');
  if (document.activeElement !== ts) ts.value = String(f.t_s - startS);
  $('play').textContent = f.paused ? 'Play' : 'Pause';
  $('play').setAttribute('aria-pressed', String(f.paused));
  $('speed').value = String(f.speed);
}
