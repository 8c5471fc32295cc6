// The Schedules panel (live only): the stored schedules, newest first, a page at a time, each
// with its window and its report's warnings; the plan editor's plan stored as a schedule;
// activate, deactivate, delete. Changes carry the token when the server needs one: asked once,
// on the first 401, kept in this module's memory for the page's life only (never in the URL,
// never in storage), sent only as an Authorization header to this page's own server.
// (auth.js holds it: the live socket's Now / Replay use it too.) Refusals are said in words (an ended schedule, the plan's limits, the rate limit…).
//
// It also knows whether a schedule is active, so that "Now" is offered only then.
import { $, state, hhmmss } from './state.js';
import { getToken, setToken } from './auth.js';

/** Schedules per page. */
export const PAGE = 8;
/** The list is refreshed this often, ms (another client may change it). */
const REFRESH_MS = 5000;

const pages = { after: [null], index: 0, next: null };
let onActive = () => {};

const api = (path) => 'api/v1/' + path;

/** A refusal in words, from the error body (`code`, `message`, `field`) and the status. */
export function refusalText(status, err) {
  const e = err || {};
  const msg = e.message || `HTTP ${status}`;
  switch (e.code) {
    case 'rate_limited': return `refused: too many changes of the live run at once — try again in a moment (${msg})`;
    case 'unauthorized': return 'refused: this server needs its token for changes';
    case 'forbidden_origin': return `refused: ${msg}`;
    case 'not_found': return `refused: that schedule is no longer stored (${msg})`;
    case 'storage_full': return `refused: the server's disk is full (${msg})`;
    case 'busy': return `refused: the server is busy — try again (${msg})`;
    default:
      if (e.field === 'end_utc') return `refused: the schedule has already ended — ${msg}`;
      if (e.field && e.field.startsWith('plan')) return `refused: the plan (${e.field}): ${msg}`;
      return `refused: ${msg}`;
  }
}

function say(text, kind = 'info') {
  const el = $('sched-status');
  el.textContent = text;
  el.dataset.kind = kind;
}

/** A change (POST/DELETE) with the token when one is known; on 401 the token is asked once
 * and the request sent again. Resolves to {ok, status, body}. */
async function change(method, path, body) {
  for (let attempt = 0; attempt < 2; attempt++) {
    const headers = { 'Content-Type': 'application/json' };
    const token = getToken();
    if (token) headers.Authorization = 'Bearer ' + token;
    const r = await fetch(api(path), { method, headers, body: body === undefined ? undefined : JSON.stringify(body), cache: 'no-store', credentials: 'same-origin' });
    const answer = await r.json().catch(() => ({}));
    if (r.status === 401 && attempt === 0) {
      const t = await askToken(!!getToken());
      if (!t) return { ok: false, status: 401, body: answer };
      setToken(t);
      continue;
    }
    return { ok: r.ok, status: r.status, body: answer };
  }
  return { ok: false, status: 401, body: {} };
}

/** Shows the token field and resolves with what is entered (or '' on cancel). */
function askToken(wrong) {
  state.tokenAsked = (state.tokenAsked || 0) + 1;
  const box = $('sched-token');
  box.hidden = false;
  $('sched-token-why').textContent = wrong ? 'The token was refused: enter it again.' : 'This server needs its token to change schedules (kept for this page only).';
  const input = $('sched-token-input');
  input.value = '';
  input.focus();
  return new Promise((resolve) => {
    const done = (t) => {
      box.hidden = true;
      $('sched-token-use').onclick = null;
      $('sched-token-cancel').onclick = null;
      input.onkeydown = null;
      input.value = '';
      resolve(t);
    };
    $('sched-token-use').onclick = () => done(input.value.trim());
    $('sched-token-cancel').onclick = () => done('');
    input.onkeydown = (e) => { if (e.key === 'Enter') done(input.value.trim()); };
  });
}

const cell = (text, cls) => Object.assign(document.createElement('td'), { textContent: text, className: cls || '' });

function button(label, title, run) {
  const b = Object.assign(document.createElement('button'), { type: 'button', textContent: label, title });
  b.addEventListener('click', async () => {
    b.disabled = true;
    try { await run(); } finally { b.disabled = false; }
  });
  return b;
}

async function act(what, method, path, body) {
  say(`${what}…`);
  let r;
  try {
    r = await change(method, path, body);
  } catch (e) {
    say(`${what}: the server did not answer (${e.message || e})`, 'error');
    return null;
  }
  if (!r.ok) {
    say(`${what} ${refusalText(r.status, r.body.error)}`, 'error');
    state.schedulesRefused = r.body.error || { code: String(r.status) };
    return null;
  }
  state.schedulesRefused = null;
  say(`${what}: done`);
  await refresh();
  return r.body;
}

function windowText(s) {
  const day = (iso) => iso.slice(0, 10);
  const a = s.start_utc, b = s.end_utc;
  return `${day(a)} ${hhmmss(a).slice(0, 5)}–${day(a) === day(b) ? '' : day(b) + ' '}${hhmmss(b).slice(0, 5)} UTC`;
}

/** A stored schedule's predicted feed error (its report's `tracking`, the worst observation):
 * {text, over, title}, or "not predicted" when it was stored without a simulate block. */
export function predictedText(report) {
  const obs = report ? report.items.filter((i) => i.kind === 'observation') : [];
  const withT = obs.filter((i) => i.tracking);
  if (!report) return { text: '…', over: false, title: '', verdict: '' };
  if (!withT.length) return { text: 'not predicted', over: false, title: 'stored without a simulate block', verdict: 'none' };
  const summ = withT.filter((i) => i.tracking.summary);
  const missing = withT.length - summ.length;
  const worst = summ.reduce((a, i) => (!a || i.tracking.summary.feed_error_mm.max > a.tracking.summary.feed_error_mm.max ? i : a), null);
  const over = summ.filter((i) => i.tracking.summary.verdict === 'over_budget').length;
  const title = withT.map((i) => {
    const t = i.tracking;
    return t.summary ? `${i.name}: RMS ${t.summary.feed_error_mm.rms.toFixed(1)} mm, max ${t.summary.feed_error_mm.max.toFixed(1)} mm over its first ${Math.round(t.simulated_s)} s (budget ${t.summary.budget_mm} mm)`
      : `${i.name}: not predicted (${t.unsimulated_reason || 'no closed loop'})`;
  }).join('\n');
  if (!worst) return { text: `⚠ not predicted (${missing})`, over: true, title, verdict: 'unsimulated' };
  const s = worst.tracking.summary;
  let text = `${over ? '⚠ ' : ''}max ${s.feed_error_mm.max.toFixed(0)} mm, RMS ${s.feed_error_mm.rms.toFixed(1)} mm · ${over ? `OVER the ${s.budget_mm} mm budget (${over} obs.)` : `within ${s.budget_mm} mm`}`;
  if (missing) text += ` · ⚠ ${missing} not predicted`;
  return { text, over: over > 0 || missing > 0, title, verdict: over ? 'over_budget' : missing ? 'unsimulated' : 'within_budget' };
}

function row(s, detail) {
  const tr = document.createElement('tr');
  tr.dataset.id = String(s.id);
  tr.dataset.active = String(s.active);
  const now = Date.now();
  const ended = Date.parse(s.end_utc) < now;
  const st = s.active ? (s.following ? 'ACTIVE · followed' : 'ACTIVE · not followed (Replay)') : ended ? 'ended' : 'stored';
  const warn = detail && detail.report ? detail.report.items_with_warnings : null;
  const warnText = warn === null ? '…' : warn ? `⚠ ${warn} item${warn > 1 ? 's' : ''}` : 'none';
  const warnTitle = detail && detail.report ? detail.report.items.filter((i) => i.warnings.length)
    .map((i) => `${i.kind} ${i.name}: ${[...new Set(i.warnings.map((w) => w.kind))].join(', ')}`).join('\n') : '';
  const w = cell(warnText, warn ? 'warn' : '');
  w.title = warnTitle;
  const pr = predictedText(detail && detail.report);
  const p = cell(pr.text, pr.over ? 'warn' : '');
  p.title = pr.title;
  p.className += ' predicted';
  tr.dataset.verdict = pr.verdict;
  tr.append(cell(String(s.id)), cell(s.name), cell(windowText(s), 'mono'), w, p, cell(st, s.active ? 'good' : ''));
  const ops = document.createElement('td');
  if (s.active) {
    ops.append(button('Deactivate', 'the live run goes back to replay; the schedule stays stored',
      () => act(`Deactivating ${s.name}`, 'POST', `schedules/${s.id}/deactivate`)));
  } else if (!ended) {
    ops.append(button('Activate', 'the live run follows it at the wall clock (now mode)',
      () => act(`Activating ${s.name}`, 'POST', `schedules/${s.id}/activate`)));
  }
  ops.append(button('Delete', 'deactivated first if active',
    async () => {
      if (!window.confirm(`Delete schedule ${s.id} "${s.name}"?`)) return;
      await act(`Deleting ${s.name}`, 'DELETE', `schedules/${s.id}`);
    }));
  tr.append(ops);
  return tr;
}

/** The current page of the list (and whether a schedule is active: anywhere, not only here). */
export async function refresh() {
  const after = pages.after[pages.index];
  let list, next;
  try {
    const r = await fetch(api(`schedules?limit=${PAGE}` + (after ? `&after=${after}` : '')), { cache: 'no-store' });
    if (!r.ok) throw new Error(`HTTP ${r.status}`);
    list = (await r.json()).schedules;
    next = r.headers.get('x-feedtrack-next-after');
  } catch (e) {
    say(`the schedules could not be read (${e.message || e})`, 'error');
    return;
  }
  pages.next = next ? Number(next) : null;
  const details = await Promise.all(list.map((s) => fetch(api(`schedules/${s.id}`), { cache: 'no-store' })
    .then((r) => (r.ok ? r.json() : null)).catch(() => null)));
  const body = $('sched-list').tBodies[0];
  body.replaceChildren(...list.map((s, k) => row(s, details[k])));
  $('sched-empty').hidden = list.length > 0 || pages.index > 0;
  $('sched-prev').disabled = pages.index === 0;
  $('sched-next').disabled = pages.next === null;
  $('sched-page').textContent = list.length ? `page ${pages.index + 1}` : '';
  state.schedules = list.map((s, k) => ({ ...s, items_with_warnings: details[k] && details[k].report ? details[k].report.items_with_warnings : null,
    predicted: predictedText(details[k] && details[k].report).text }));
  // Whether any schedule is active: the page's list may not hold it.
  let active = list.some((s) => s.active);
  if (!active && pages.index > 0) {
    try {
      const r = await fetch(api('schedules?limit=1000'), { cache: 'no-store' });
      active = r.ok && (await r.json()).schedules.some((s) => s.active);
    } catch (_) { /* keep what the page shows */ }
  }
  state.scheduleActive = active;
  onActive(active);
}

/** The plan editor's plan, stored as a schedule named by the field beside the button. */
async function storePlan() {
  let plan;
  try {
    plan = JSON.parse($('plan-request').value);
  } catch (e) {
    say(`the plan editor's plan is not JSON: ${e.message}`, 'error');
    return;
  }
  const name = $('sched-name').value.trim() || 'from the console';
  const stored = await act(`Storing "${name}"`, 'POST', 'schedules', { name, plan });
  if (stored) {
    const w = stored.report ? stored.report.items_with_warnings : 0;
    say(`stored as schedule ${stored.id}` + (w ? ` with warnings on ${w} item${w > 1 ? 's' : ''}` : ', no warnings'), w ? 'warn' : 'info');
  }
}

/** Sets the panel up (live only; offline it stays hidden: the page's own solver stores
 * nothing). `activeChanged(bool)` is told whether a schedule is active after each refresh. */
export function setupSchedules(mode, activeChanged) {
  onActive = activeChanged;
  const box = $('schedules-box');
  box.hidden = mode !== 'live';
  if (mode !== 'live') {
    activeChanged(false);
    return;
  }
  $('sched-store').addEventListener('click', storePlan);
  $('sched-prev').addEventListener('click', () => { if (pages.index > 0) { pages.index--; refresh(); } });
  $('sched-next').addEventListener('click', () => {
    if (pages.next === null) return;
    pages.after[pages.index + 1] = pages.next;
    pages.index++;
    refresh();
  });
  // Not before the live run's first frame: the page's first requests are its own (the
  // connections they hold would delay the socket's upgrade by seconds).
  const first = () => (state.frames > 0 ? refresh() : setTimeout(first, 300));
  first();
  setInterval(() => { if (!document.hidden && state.frames > 0) refresh(); }, REFRESH_MS);
}
