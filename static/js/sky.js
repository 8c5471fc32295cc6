// The sky panel: the tracked source's pass over the next hours in azimuth and elevation (a
// polar plot: zenith in the centre, the horizon at the rim, north up, east right), the zenith
// limit as a circle, the observable part of the pass bright, the now-point, and the window.
import { $, state, hhmmss } from './state.js';

export function drawSky(scn, f) {
  const cv = $('sky');
  const ctx = cv.getContext('2d');
  const w = cv.width, h = cv.height, cx = w / 2, cy = h / 2, R = Math.min(w, h) / 2 - 14;
  ctx.clearRect(0, 0, w, h);
  const at = (az, el) => {
    const r = R * (90 - el) / 90, a = az * Math.PI / 180;
    return [cx + r * Math.sin(a), cy - r * Math.cos(a)];
  };
  ctx.strokeStyle = '#34465f';
  ctx.lineWidth = 1;
  for (const el of [0, 30, 60]) {
    ctx.beginPath(); ctx.arc(cx, cy, R * (90 - el) / 90, 0, 2 * Math.PI); ctx.stroke();
  }
  ctx.fillStyle = '#8fa1b6';
  ctx.font = '11px sans-serif';
  ctx.fillText('N', cx - 4, cy - R - 4);
  ctx.fillText('E', cx + R + 4, cy + 4);
  ctx.fillText('S', cx - 4, cy + R + 12);
  ctx.fillText('W', cx - R - 14, cy + 4);
  const src = scn && scn.source;
  const limit = src ? src.zenith_limit_deg : (scn && scn.system.reflector ? scn.system.reflector.max_zenith_deg : null);
  if (limit) {
    ctx.strokeStyle = '#ffb347';
    ctx.setLineDash([5, 3]);
    ctx.beginPath(); ctx.arc(cx, cy, R * limit / 90, 0, 2 * Math.PI); ctx.stroke();
    ctx.setLineDash([]);
    ctx.fillStyle = '#ffb347';
    ctx.fillText(`${limit}°`, cx + R * limit / 90 * 0.72 + 2, cy - R * limit / 90 * 0.72);
  }
  const note = $('sky-note');
  const nowPoint = () => {
    if (!(f && f.sky)) return;
    const [x, y] = at(f.sky.azimuth_deg, f.sky.elevation_deg);
    ctx.fillStyle = '#ff4d4d';
    ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI); ctx.fill();
  };
  if (!src) {
    nowPoint();
    note.textContent = f && f.mode === 'now' ? 'red: where the schedule\'s source is now; its items: the timeline' : 'no source tracked (the preset\'s trajectory)';
    return;
  }
  // The pass: dim below the limit's circle, bright within it.
  const t0 = Date.parse(src.from_utc);
  for (let k = 1; k < src.pass.length; k++) {
    const a = src.pass[k - 1], b = src.pass[k];
    if (!a || !b || a[1] < 0 || b[1] < 0) continue;
    const inside = 90 - a[1] <= limit && 90 - b[1] <= limit;
    ctx.strokeStyle = inside ? '#5cc8ff' : '#3b4d66';
    ctx.lineWidth = inside ? 3 : 1.5;
    ctx.beginPath(); ctx.moveTo(...at(a[0], a[1])); ctx.lineTo(...at(b[0], b[1])); ctx.stroke();
  }
  // Ticks at whole hours along the pass above the horizon, labelled every second hour, each
  // label put where it covers neither the pass, the now-point nor another label.
  ctx.fillStyle = '#8fa1b6';
  ctx.font = '10px sans-serif';
  const pts = [];
  for (let k = 1; k < src.pass.length; k++) {
    const a = src.pass[k - 1], b = src.pass[k];
    if (!a || !b || a[1] < 0 || b[1] < 0) continue;
    const [ax, ay] = at(a[0], a[1]), [bx, by] = at(b[0], b[1]);
    for (let s = 0; s <= 4; s++) pts.push([ax + (bx - ax) * s / 4, ay + (by - ay) * s / 4]);
  }
  const nowXY = f && f.sky ? at(f.sky.azimuth_deg, f.sky.elevation_deg) : null;
  const placed = [];
  const first = Math.ceil(t0 / 3600e3) * 3600e3;
  for (let t = first; t <= t0 + (src.pass.length - 1) * src.step_s * 1000; t += 3600e3) {
    const p = src.pass[Math.round((t - t0) / 1000 / src.step_s)];
    if (!p || p[1] <= 0) continue;
    const [x, y] = at(p[0], p[1]);
    ctx.fillRect(x - 1.5, y - 1.5, 3, 3);
    if (new Date(t).getUTCHours() % 2 === 0) placed.push(placeLabel(ctx, new Date(t).toISOString().slice(11, 13) + 'h', x, y, pts, nowXY, placed, w, h));
  }
  state.skyLabels = placed;
  nowPoint();
  const now = f && f.utc ? Date.parse(f.utc) : Date.now();
  const w0 = src.windows.find((x) => Date.parse(x.end_utc) >= now);
  note.textContent = `${src.name}: ` + (w0
    ? `observable (zenith ≤ ${limit}°) ${hhmmss(w0.start_utc)}–${hhmmss(w0.end_utc)} UTC`
    : `not within ${limit}° of the zenith in the next 24 h`) + ' · red: now · dots: whole hours UTC';
}

/** Draws `text` beside the point (x, y) at the first of eight places that covers the fewest
 * pass points, not the now-point, no label placed before and stays on the canvas; returns its
 * box [left, top, right, bottom] with what it covers (`pass` points, `now`). */
function placeLabel(ctx, text, x, y, pts, nowXY, placed, w, h) {
  const tw = ctx.measureText(text).width, th = 9;
  const near = [[x + 5, y + 4], [x - 5 - tw, y + 4], [x - tw / 2, y - 6], [x - tw / 2, y + 13],
    [x + 5, y - 5], [x - 5 - tw, y - 5], [x + 5, y + 13], [x - 5 - tw, y + 13]];
  // Farther out too (a tick beside the now-point), each still on a side of its tick.
  const cands = [...near, [x + 14, y + 4], [x - 14 - tw, y + 4], [x - tw / 2, y - 15], [x - tw / 2, y + 22]];
  const inBox = (b, px, py, m) => px >= b[0] - m && px <= b[2] + m && py >= b[1] - m && py <= b[3] + m;
  let best = null;
  for (const [lx, ly] of cands) {
    const box = [lx, ly - th, lx + tw, ly + 1];
    const pass = pts.filter(([px, py]) => inBox(box, px, py, 1.5)).length;
    const now = !!nowXY && inBox(box, nowXY[0], nowXY[1], 6);
    const clash = placed.some((o) => !(o.box[2] < box[0] || box[2] < o.box[0] || o.box[3] < box[1] || box[3] < o.box[1]));
    const off = box[0] < 0 || box[2] > w || box[1] < 0 || box[3] > h;
    const score = pass + (now ? 1000 : 0) + (clash ? 500 : 0) + (off ? 200 : 0);
    if (!best || score < best.score) best = { score, box, pass, now, lx, ly };
    if (score === 0) break;
  }
  // A label that can only sit on the now-point or another label is left out (the dot says it).
  if (best.now || best.score >= 500) return { text, box: best.box, pass: best.pass, now: false, skipped: true };
  ctx.fillText(text, best.lx, best.ly);
  return { text, box: best.box, pass: best.pass, now: best.now };
}
