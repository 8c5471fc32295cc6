// The page's shared state. window.feedtrack mirrors what is shown (the browser tests read it).

export const $ = (id) => document.getElementById(id);
export const params = new URLSearchParams(location.search);

export const state = {
  mode: '', backend: '', frames: 0, frame: null, scenario: null, t_s: 0, paused: false, speed: 60,
  // CPU per frame: solve (offline) + curves + upload, and the draw call, ms (running means).
  frame_cpu_ms: 0, draw_cpu_ms: 0, first_frame_ms: null, connection: '', bench: null, error: '',
};
window.feedtrack = state;
