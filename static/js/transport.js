// Where frames come from, behind one interface: the server's live run (WebSocket
// /api/v1/live) or the same solver in this page on a local clock (offline).
//
//   const t = createTransport(mode, { onScenario, onStatus, onServerError }, { token, preset });
//   t.start()                      connect (live) or start the initial preset (offline)
//   t.nextFrame()                  → { text, solveMs } or null: the latest frame, once
//   t.paused                       the clock's state as known before the first frame
//   t.startS()                     scenario time of the trajectory's start, s
//   t.pause() t.resume() t.setSpeed(factor) t.seek(t_s) t.scenario(preset, trajectory?)
//   t.startup()                    back to the startup run (the server's, or the page's first)
//   t.followNow() t.replay()       live only: follow the active schedule / leave now mode
//   t.plan(requestText)            → Promise of the plan answer (POST /api/v1/plan or in wasm)
//
// Events: onScenario(text) with the `{"type":"scenario",…}` message, onStatus(text, good) for the
// connection line, onServerError(detail) for a control message or scenario refused (`detail`:
// the error body's `error`: code, message, field, next_window).
import { OfflineRun, plan_json } from '../pkg/feedtrack_web.js';
import { getToken, setToken } from './auth.js';

/** Whether the page is served by `feedtrack serve` (its API answers). */
export async function probeLive(timeoutMs = 1500) {
  try {
    const ctl = new AbortController();
    const timer = setTimeout(() => ctl.abort(), timeoutMs);
    const r = await fetch('api/v1/health', { signal: ctl.signal, cache: 'no-store' });
    clearTimeout(timer);
    return r.ok && (await r.json()).status === 'ok';
  } catch (_) {
    return false;
  }
}

/** While disconnected, /health is asked this often, ms (and each probe waits at most this). */
export const PROBE_MS = 500;

export function createTransport(mode, handlers, options = {}) {
  return mode === 'live' ? new LiveTransport(handlers, options) : new OfflineTransport(handlers, options);
}

// Scenario time of the trajectory's first sample, as the server's `start_s`: a list of
// waypoints or samples starts at its first t_s, every other trajectory at 0.
function trajectoryStart(traj) {
  const list = traj && (traj.type === 'waypoints' ? traj.waypoints : traj.type === 'samples' ? traj.samples : null);
  return list && list.length ? list[0].t_s : 0;
}

class LiveTransport {
  constructor(handlers, { token = '' } = {}) {
    this.mode = 'live';
    this.on = handlers;
    if (token) setToken(token);
    this.ws = null;
    this.pending = null;        // latest frame text, not yet taken (latest wins)
    this.reconnect = { attempts: 0, timer: null };
    this.start0 = 0;
  }

  start() {
    this.connect();
  }

  connect() {
    const url = (location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host +
      location.pathname.replace(/[^/]*$/, '') + 'api/v1/live' +
      (getToken() ? '?token=' + encodeURIComponent(getToken()) : '');
    this.on.onStatus('connecting…', false);
    const ws = new WebSocket(url);
    this.ws = ws;
    ws.onopen = () => {
      this.reconnect.attempts = 0;
      this.retryAt = null;
      this.on.onStatus('live', true);
    };
    ws.onmessage = (ev) => {
      const t = ev.data;
      if (t.startsWith('{"type":"frame"')) {
        this.pending = t;
        return;
      }
      const m = JSON.parse(t);
      if (m.type === 'scenario') {
        this.start0 = trajectoryStart(m.trajectory);
        this.on.onScenario(t);
      } else if (m.type === 'error') this.on.onServerError(m.error);
    };
    ws.onclose = () => {
      this.ws = null;
      // Exponential backoff with jitter: 0.5 s, 1 s, 2 s … up to 30 s, ×(0.5…1); meanwhile
      // /health is probed (cheap, no socket slot) so that the page is back within about a
      // second of the server answering, whatever the backoff has grown to.
      const base = Math.min(30000, 500 * 2 ** this.reconnect.attempts++);
      const delay = base * (0.5 + Math.random() / 2);
      this.retryAt = performance.now() + delay;
      this.on.onStatus('disconnected — retrying in ' + (delay / 1000).toFixed(1) + ' s', false);
      clearTimeout(this.reconnect.timer);
      this.reconnect.timer = setTimeout(() => this.retry(), delay);
      this.probe(base);
    };
  }

  /** The next connection attempt (the backoff's, or the probe's), once. */
  retry() {
    clearTimeout(this.reconnect.timer);
    clearTimeout(this.reconnect.probe);
    this.reconnect.probe = null;
    if (this.ws) return;
    this.lastAttempt = performance.now();
    this.connect();
  }

  /** Probes /health every PROBE_MS while disconnected; a healthy answer connects at once —
   * unless the last attempt was under min(backoff, 1.5 s) ago (a server that answers /health
   * but refuses the socket is not hammered). */
  probe(base) {
    clearTimeout(this.reconnect.probe);
    const tick = async () => {
      if (this.ws) return;
      const ok = await probeLive(PROBE_MS);
      if (this.ws) return;
      const since = performance.now() - (this.lastAttempt || 0);
      if (ok && since >= Math.min(base, 1500)) {
        this.retry();
        return;
      }
      this.reconnect.probe = setTimeout(tick, PROBE_MS);
    };
    this.reconnect.probe = setTimeout(tick, PROBE_MS);
  }

  send(op) {
    // The token (when one was given) with each change: the socket may have opened without it.
    const t = getToken();
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(JSON.stringify(t && op.op !== 'subscribe' ? { ...op, token: t } : op));
  }

  nextFrame() {
    const text = this.pending;
    this.pending = null;
    return text ? { text, solveMs: 0 } : null;
  }

  // Unknown until the first frame: the server's clock runs.
  get paused() { return false; }
  startS() { return this.start0; }
  pause() { this.send({ op: 'pause' }); }
  resume() { this.send({ op: 'resume' }); }
  setSpeed(factor) { this.send({ op: 'speed', factor }); }
  seek(t_s) { this.send({ op: 'seek', t_s }); }
  scenario(preset, trajectory) { this.send({ op: 'scenario', preset, trajectory }); }
  startup() { this.send({ op: 'startup' }); }
  followNow() { this.send({ op: 'now' }); }
  replay() { this.send({ op: 'replay' }); }

  async plan(text) {
    const r = await fetch('api/v1/plan', { method: 'POST', body: text, headers: { 'Content-Type': 'application/json' } });
    const answer = await r.json();
    if (!r.ok) throw new Error(answer.error ? answer.error.message : r.statusText);
    return answer;
  }
}

class OfflineTransport {
  constructor(handlers, { preset = 'fast-like' } = {}) {
    this.mode = 'offline';
    this.on = handlers;
    this.preset = preset;
    this.run = null;            // the OfflineRun
    this.clock = { t0: 0, wall0: performance.now(), speed: 60, paused: false };
  }

  start() {
    this.scenario(this.preset);
  }

  startup() {
    this.scenario(this.preset);
  }

  now() {
    const c = this.clock;
    return c.paused ? c.t0 : c.t0 + (performance.now() - c.wall0) / 1000 * c.speed;
  }

  rebase() {
    this.clock.t0 = this.now();
    this.clock.wall0 = performance.now();
  }

  // A refused preset or trajectory keeps the run going and is reported as the server would.
  scenario(preset, trajectory) {
    try {
      this.run = new OfflineRun(preset, trajectory ? JSON.stringify(trajectory) : '');
    } catch (e) {
      let detail = { message: String(e && e.message || e) };
      try { detail = JSON.parse(String(e)).error; } catch (_) { /* a plain message */ }
      this.on.onServerError(detail);
      return;
    }
    const c = this.clock;
    this.clock = { t0: this.run.start_s(), wall0: performance.now(), speed: c.speed, paused: c.paused };
    this.on.onScenario(this.run.scenario_json());
    this.on.onStatus('offline — the solver runs in this page', true);
  }

  nextFrame() {
    if (!this.run) return null;
    const t0 = performance.now();
    const text = this.run.frame_json(this.now(), Date.now(), this.clock.speed, this.clock.paused);
    return { text, solveMs: performance.now() - t0 };
  }

  get paused() { return this.clock.paused; }
  startS() { return this.run ? this.run.start_s() : 0; }
  pause() { this.rebase(); this.clock.paused = true; }
  resume() { this.rebase(); this.clock.paused = false; }
  setSpeed(factor) { this.rebase(); this.clock.speed = factor; }
  seek(t_s) {
    this.clock.t0 = t_s;
    this.clock.wall0 = performance.now();
  }
  // The page's own solver has no schedules: always a replay.
  followNow() {}
  replay() {}

  async plan(text) {
    return JSON.parse(plan_json(text));
  }
}
