// Downloads: the view as PNG (taken right after a draw) and the frames shown as CSV.
import { $ } from './state.js';

const history = [];            // rows for the CSV export
const maxRows = 200000;
let wantShot = false;

export function setupExport() {
  $('shot').addEventListener('click', () => { wantShot = true; });
  $('csv').addEventListener('click', exportCsv);
}

function download(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

/** Call right after drawing, in the same task: the canvas still holds the frame. */
export function afterRender(canvas) {
  if (!wantShot) return;
  wantShot = false;
  canvas.toBlob((b) => b && download('feedtrack.png', b), 'image/png');
}

function exportCsv() {
  const head = 't_s,cable,unstretched_length_m,length_rate_m_s,horizontal_tension_n,vertical_force_body_n,vertical_force_anchor_n,anchor_azimuth_deg,tension_body_n,tension_anchor_n,within_limits\n';
  const lines = history.map((r) => r.join(',')).join('\n');
  download('feedtrack-trajectory.csv', new Blob([head + lines + '\n'], { type: 'text/csv' }));
}

/** Keeps frame `f`'s cables for the CSV (the last 200 000 rows). */
export function record(f) {
  for (let i = 0; i < f.cables.length; i++) {
    const c = f.cables[i];
    history.push([f.t_s, i + 1, c.unstretched_length_m, c.length_rate_m_s, c.horizontal_tension_n,
      c.vertical_force_body_n, c.vertical_force_anchor_n, c.anchor_azimuth_deg, c.tension_body_n,
      c.tension_anchor_n, c.within_limits]);
  }
  if (history.length > maxRows) history.splice(0, history.length - maxRows);
}

/** A new scenario: forget the rows of the last one. */
export function clearHistory() {
  history.length = 0;
}
