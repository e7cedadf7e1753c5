/**
 * Shared set-up of the Analysis view's 2-D canvases (pole map, Nyquist, heatmap).
 */

/**
 * Size a canvas to its parent's width (and its own CSS height, else `defaultHeight`) at the
 * device's pixel ratio, so lines stay sharp on HiDPI screens, and return its cleared 2-D
 * context drawing in CSS pixels with the plots' font; null when the browser gives no context.
 * @param {HTMLCanvasElement} canvas
 * @param {number} defaultHeight CSS pixels
 * @returns {{ g: CanvasRenderingContext2D, w: number, h: number } | null}
 */
export function prepareCanvas(canvas, defaultHeight) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.parentElement?.clientWidth || 400;
  const h = canvas.clientHeight || defaultHeight;
  canvas.width = Math.round(w * dpr);
  canvas.height = Math.round(h * dpr);
  canvas.style.width = `${w}px`;
  const g = canvas.getContext('2d');
  if (!g) return null;
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, w, h);
  g.font = '11px system-ui, sans-serif';
  return { g, w, h };
}
