// The wgpu viewer (wasm) on its canvas: creation with the WebGL2 fallback, sizing, camera input
// (drag, wheel, pinch, double-click to follow the cabin) and the tension legend.
import { Viewer, legend_gradient, margin_gradient } from '../pkg/feedtrack_web.js';
import { $ } from './state.js';

export class View {
  constructor(canvas, viewer) {
    this.canvas = canvas;       // the <canvas id="canvas"> drawn on
    this.viewer = viewer;       // the wasm Viewer
  }

  /** A viewer for `pref` ('auto', 'webgl' or 'webgpu') on #canvas. */
  static async create(pref) {
    const canvas = $('canvas');
    try {
      return new View(canvas, await Viewer.create(canvas, pref));
    } catch (e) {
      if (pref === 'webgpu') throw e;       // forced: say so rather than hide it
      // A canvas holds one kind of context: fall back to WebGL2 on a fresh one.
      const fresh = document.createElement('canvas');
      fresh.id = 'canvas';
      fresh.setAttribute('aria-label', canvas.getAttribute('aria-label'));
      canvas.replaceWith(fresh);
      return new View(fresh, await Viewer.create(fresh, 'webgl'));
    }
  }

  showLegendBar() {
    $('legend-bar').style.background = 'linear-gradient(to right, ' + legend_gradient() + ')';
    $('cap-bar').style.background = 'linear-gradient(to right, ' + margin_gradient() + ')';
  }

  /** The legends for scenario `m` (after `viewer.set_scenario`): the tension scale (fixed from
   * the cables' limits, which are marked on it) and the focal cap's margin in its own map. */
  showLegend(m) {
    const [lo, hi] = this.viewer.tension_range();
    const kN = (x) => (x / 1000).toFixed(x < 1e4 ? 1 : 0) + ' kN';
    $('legend-lo').textContent = kN(lo);
    $('legend-hi').textContent = kN(hi);
    const lim = this.viewer.tension_limits();
    const bar = $('legend-bar');
    bar.dataset.lo = String(lo);
    bar.dataset.hi = String(hi);
    ['limit-min', 'limit-max'].forEach((id, k) => {
      const el = $(id);
      el.hidden = lim.length !== 2;
      if (lim.length === 2) {
        el.style.left = `calc(${(100 * (lim[k] - lo) / (hi - lo)).toFixed(2)}% - 1px)`;
        el.dataset.n = String(lim[k]);
        el.title = (k ? 'maximum' : 'minimum') + ' tension ' + kN(lim[k]);
      }
    });
    $('legend-limits').textContent = lim.length === 2 ? `limits ${kN(lim[0])} · ${kN(lim[1])}` : 'no tension limits';
    $('legend-title').textContent = lim.length === 2 ? 'cable tension (scale fixed by the limits)' : 'cable tension';
    const [clo, chi] = this.viewer.cap_margin_range();
    $('cap-legend').hidden = !(chi > 0);
    $('cap-lo').textContent = kN(clo);
    $('cap-hi').textContent = kN(chi);
  }

  /** Keeps the drawing buffer at the canvas's size and wires the camera to the pointer. */
  setupInput() {
    const { canvas, viewer } = this;
    const fit = () => {
      const dpr = window.devicePixelRatio || 1;
      const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
      const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
      if (canvas.width !== w || canvas.height !== h) {
        canvas.width = w;
        canvas.height = h;
      }
      viewer.resize(w, h, dpr);
    };
    new ResizeObserver(fit).observe(canvas);
    fit();
    let drag = null;
    const touches = new Map();   // two fingers: pinch to zoom
    let pinch = 0;
    canvas.addEventListener('contextmenu', (e) => e.preventDefault());
    canvas.addEventListener('pointerdown', (e) => {
      canvas.setPointerCapture(e.pointerId);
      touches.set(e.pointerId, [e.clientX, e.clientY]);
      drag = touches.size === 1 ? { x: e.clientX, y: e.clientY, button: e.button } : null;
      pinch = 0;
    });
    canvas.addEventListener('pointermove', (e) => {
      if (touches.has(e.pointerId)) touches.set(e.pointerId, [e.clientX, e.clientY]);
      if (touches.size === 2) {
        const [a, b] = [...touches.values()];
        const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
        if (pinch > 0 && d > 0) viewer.zoom(pinch / d);
        pinch = d;
        return;
      }
      if (!drag) return;
      viewer.drag(e.clientX - drag.x, e.clientY - drag.y, drag.button, canvas.clientHeight);
      drag.x = e.clientX;
      drag.y = e.clientY;
    });
    const up = (e) => { touches.delete(e.pointerId); drag = null; pinch = 0; };
    canvas.addEventListener('pointerup', up);
    canvas.addEventListener('pointercancel', up);
    canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      viewer.zoom(Math.exp(e.deltaY * (e.ctrlKey ? 0.01 : 0.0015)));   // ctrlKey: pinch
    }, { passive: false });
    canvas.addEventListener('dblclick', () => viewer.toggle_follow());
    canvas.tabIndex = 0;
  }
}
