// The page's shared state. window.feedtrack mirrors what is shown (the browser tests read it).

export const $ = (id) => document.getElementById(id);
export const params = new URLSearchParams(location.search);

/** One fixed colour per cable, used by the plots, the table's swatches and the 3-D labels
 * (Okabe & Ito's colour-blind-safe set, then two more). */
export const CABLE_COLORS = ['#e69f00', '#56b4e9', '#009e73', '#f0e442', '#0072b2', '#d55e00', '#cc79a7', '#ffffff'];
export const cableColor = (i) => CABLE_COLORS[i % CABLE_COLORS.length];

/** Live: after this long without a frame the page is marked stale, ms. */
export const STALE_MS = 2000;

export const state = {
  mode: '', backend: '', frames: 0, frame: null, scenario: null, t_s: 0, paused: false, speed: 60,
  // CPU per frame: solve (offline) + curves + upload, and the draw call, ms (running means).
  frame_cpu_ms: 0, draw_cpu_ms: 0, first_frame_ms: null,
  // CPU of the last scenario message in the viewer (parse, static scene from its data, upload), ms.
  // and of its static scene alone.
  scenario_cpu_ms: 0, static_scene_cpu_ms: 0, connection: '', bench: null, error: '',
  // Data age: when the last new frame came (performance.now()), and since when it is stale.
  last_frame_at: null, stale: false, stale_since: null,
  // For the tests: the last composited screenshot and CSV download.
  lastShot: null, lastCsv: null, plotColors: [],
};
window.feedtrack = state;

export const hhmmss = (iso) => (iso || '').slice(11, 19);

/** A frame's `anchor_azimuth_deg` (from +x, east, counter-clockwise) as a compass azimuth
 * (from north through east, 0…360°): the one convention of every panel (header, sky, table). */
export const compassDeg = (fromXCcwDeg) => ((90 - fromXCcwDeg) % 360 + 360) % 360;

/** Why a frame has no solution (its `status`), in words: the cabin is shown parked. */
export const NO_SOLUTION_WORDS = {
  not_observable: 'source beyond the zenith limit',
  infeasible: 'no equilibrium with all cables taut',
  error: 'no solution',
};

/** "1 h 05 min" / "12 min 30 s" for a duration in ms. */
export function duration(ms) {
  const s = Math.max(0, Math.round(ms / 1000));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), r = s % 60;
  if (h) return `${h} h ${String(m).padStart(2, '0')} min`;
  return `${m} min ${String(r).padStart(2, '0')} s`;
}
