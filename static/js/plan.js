// The observation-plan panel: an editable request, planned by the transport (the server's
// POST /api/v1/plan live, the wasm planner offline), and its timeline with the warnings marked.
import { catalogue_json } from '../pkg/feedtrack_web.js';
import { $, state } from './state.js';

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

export function setupPlan(transport) {
  $('plan-request').value = JSON.stringify(defaultPlan(), null, 1);
  $('plan-run').addEventListener('click', () => runPlan(transport));
}

async function runPlan(transport) {
  const text = $('plan-request').value;
  let answer;
  try {
    answer = await transport.plan(text);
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
