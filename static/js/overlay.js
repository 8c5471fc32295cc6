// Orientation over the 3-D view: tower and cable numbers (the cable's fixed colour), a north
// arrow, a scale bar at the point looked at, and a marker that keeps the cabin visible at any
// zoom (and says PARKED when the instant has no solution). Positions come from the viewer
// (`Viewer.overlay`: the camera's projection of the solver's geometry).
import { $, cableColor, state } from './state.js';

const labels = { towers: [], cables: [] };
const NICE_M = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000];
/** The cabin marker's least radius on screen, CSS px. */
export const MIN_CABIN_PX = 7;

function ensure(list, n, cls, text, color) {
  const host = $('overlay');
  while (list.length < n) {
    const i = list.length;
    const d = document.createElement('div');
    d.className = 'label3d ' + cls;
    d.textContent = text(i);
    if (color) d.style.background = color(i);
    host.appendChild(d);
    list.push(d);
  }
  while (list.length > n) list.pop().remove();
}

/** Where the line from the view's centre toward `p` (or, behind the camera, away from it)
 * leaves the view, inset by 20 px. */
function edgePoint(p, w, h) {
  const cx = w / 2, cy = h / 2;
  let [dx, dy] = p ? [p[0] - cx, p[1] - cy] : [0, 1];
  if (!p) dy = 1;
  const k = Math.min((cx - 20) / Math.max(Math.abs(dx), 1e-6), (cy - 20) / Math.max(Math.abs(dy), 1e-6));
  return [cx + dx * k, cy + dy * k];
}

function place(el, p) {
  el.style.display = p ? '' : 'none';
  if (p) el.style.left = p[0] + 'px', el.style.top = p[1] + 'px';
}

/** Updates the overlay from the viewer for a canvas of CSS size `w × h`; `parkedWhy` is the
 * reason when the frame has no solution. */
export function drawOverlay(viewer, w, h, parkedWhy) {
  const o = JSON.parse(viewer.overlay(w, h));
  state.overlay = o;
  if (!o.anchors) return;
  ensure(labels.towers, o.anchors.length, 'tower', (i) => 'T' + (i + 1));
  ensure(labels.cables, o.cables.length, 'cable', (i) => String(i + 1), cableColor);
  o.anchors.forEach((p, i) => place(labels.towers[i], p && [p[0], p[1] - 14]));
  o.cables.forEach((p, i) => place(labels.cables[i], p));
  // North arrow: the screen direction of +y (north) at the point looked at.
  const ang = Math.atan2(o.north[0], -o.north[1]) * 180 / Math.PI;
  $('north-arrow').style.transform = `rotate(${ang.toFixed(1)}deg)`;
  $('compass').dataset.angle = ang.toFixed(1);
  // Scale bar: the round length nearest 120 px at the point looked at.
  const bar = $('scale-bar');
  if (o.px_per_m > 0) {
    const m = NICE_M.reduce((best, x) => (Math.abs(x * o.px_per_m - 120) < Math.abs(best * o.px_per_m - 120) ? x : best));
    const px = m * o.px_per_m;
    bar.hidden = !(px > 8 && px < w);
    $('scale-line').style.width = px.toFixed(0) + 'px';
    $('scale-text').textContent = m + ' m (at the point looked at)';
    bar.dataset.metres = String(m);
  } else {
    bar.hidden = true;
  }
  // The cabin: a ring of at least MIN_CABIN_PX around it, so it can always be found; when it
  // is off the view (or behind the camera), a marker at the edge points to it.
  const mk = $('cabin-marker');
  const r = Math.max(MIN_CABIN_PX, (o.cabin_px || 0) + 3);
  const on = o.cabin && o.cabin[0] >= 0 && o.cabin[0] <= w && o.cabin[1] >= 0 && o.cabin[1] <= h;
  const show = !on || o.cabin_px < 14 || parkedWhy;
  mk.style.display = show ? 'block' : 'none';
  mk.className = parkedWhy ? 'parked' : (on ? '' : 'offscreen');
  mk.dataset.parked = parkedWhy ? 'true' : 'false';
  mk.dataset.offscreen = on ? 'false' : 'true';
  if (show) {
    const [x, y] = on ? o.cabin : edgePoint(o.cabin, w, h);
    mk.style.left = x + 'px';
    mk.style.top = y + 'px';
    mk.style.width = mk.style.height = (2 * (on ? r : MIN_CABIN_PX)) + 'px';
    const text = parkedWhy ? 'PARKED — ' + parkedWhy : (on ? '' : 'cabin this way (r: reset view)');
    if (mk.textContent !== text) mk.replaceChildren(...(text ? [Object.assign(document.createElement('span'), { textContent: text })] : []));
  }
}
