// Small live plots on a 2D canvas: lines over time and bars per strike. No dependencies.
// `niceCeiling` and `toPixels` are pure (node-tested); the draw functions only paint.

/** The smallest 1, 2 or 5 x 10^k at or above `v` (> 0): a round top for an axis. */
export function niceCeiling(v) {
  if (!(v > 0)) return 1;
  const p = 10 ** Math.floor(Math.log10(v));
  for (const m of [1, 2, 5, 10]) if (m * p >= v * (1 - 1e-12)) return m * p;
  return 10 * p;
}

/** Map values in [0, top] to canvas y in [height - pad, pad] (larger values higher up). */
export function toPixels(values, top, height, pad = 4) {
  return values.map((v) => height - pad - (Math.min(Math.max(v, 0), top) / top) * (height - 2 * pad));
}

function frame(ctx, title, top, unit) {
  const { width: w, height: h } = ctx.canvas;
  ctx.clearRect(0, 0, w, h);
  ctx.fillStyle = '#11151c';
  ctx.fillRect(0, 0, w, h);
  ctx.fillStyle = '#9aa6b8';
  ctx.font = '12px system-ui, sans-serif';
  ctx.fillText(`${title} (top ${top} ${unit})`, 6, 14);
}

/** series: [{label, colour, points: [[t, v], ...]}], drawn over the last `span` of t. */
export function drawLines(canvas, title, unit, series, span) {
  const ctx = canvas.getContext('2d');
  const all = series.flatMap((s) => s.points.map((p) => p[1]));
  const top = niceCeiling(Math.max(...all, 0));
  frame(ctx, title, top, unit);
  const tEnd = Math.max(...series.flatMap((s) => s.points.map((p) => p[0])), 0);
  series.forEach((s, k) => {
    const pts = s.points.filter((p) => p[0] >= tEnd - span);
    const ys = toPixels(pts.map((p) => p[1]), top, canvas.height);
    ctx.strokeStyle = s.colour;
    ctx.fillStyle = s.colour;
    ctx.beginPath();
    pts.forEach((p, i) => {
      const x = canvas.width * (1 - (tEnd - p[0]) / span);
      if (s.dots) ctx.fillRect(x - 2, ys[i] - 2, 5, 5); else if (i) ctx.lineTo(x, ys[i]); else ctx.moveTo(x, ys[i]);
    });
    ctx.stroke();
    ctx.fillText(s.label, canvas.width - 150, 14 + 14 * (k + 1));
  });
}

/** bars: [{value, colour, label}], oldest first, one per strike. */
export function drawBars(canvas, title, unit, bars) {
  const ctx = canvas.getContext('2d');
  const top = niceCeiling(Math.max(...bars.map((b) => b.value), 0));
  frame(ctx, title, top, unit);
  const w = canvas.width / Math.max(bars.length, 10);
  const ys = toPixels(bars.map((b) => b.value), top, canvas.height, 18);
  bars.forEach((b, i) => {
    ctx.fillStyle = b.colour;
    ctx.fillRect(i * w + 2, ys[i], w - 4, canvas.height - 18 - ys[i]);
    ctx.fillStyle = '#cfd7e3';
    ctx.fillText(b.label, i * w + 3, canvas.height - 4);
  });
}
