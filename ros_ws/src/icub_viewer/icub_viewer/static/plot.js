// Line plots on a plain canvas: no JS library, so the page loads nothing from outside.
'use strict';

function makeCanvas(parent, width, height) {
  const canvas = document.createElement('canvas');
  canvas.width = width;
  canvas.height = height;
  parent.appendChild(canvas);
  return canvas;
}

// series: [{xs, ys, color, dash}]; a null in ys leaves a gap. opts: {title, xmin, xmax}.
function drawPlot(canvas, series, opts) {
  const ctx = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height;
  const left = 38, right = 6, top = 15, bottom = 6;
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, W, H);
  let xmin = opts.xmin, xmax = opts.xmax, ymin = Infinity, ymax = -Infinity;
  for (const s of series) {
    for (let i = 0; i < s.ys.length; i++) {
      const y = s.ys[i];
      if (y === null || !isFinite(y)) continue;
      ymin = Math.min(ymin, y);
      ymax = Math.max(ymax, y);
      if (opts.xmin === undefined) { xmin = Math.min(xmin ?? s.xs[i], s.xs[i]); }
      if (opts.xmax === undefined) { xmax = Math.max(xmax ?? s.xs[i], s.xs[i]); }
    }
  }
  ctx.fillStyle = '#333';
  ctx.font = '11px sans-serif';
  ctx.fillText(opts.title, left, 11);
  ctx.strokeStyle = '#ddd';
  ctx.setLineDash([]);
  ctx.strokeRect(left, top, W - left - right, H - top - bottom);
  if (!isFinite(ymin) || xmin === undefined || xmax === undefined) return;
  if (ymax - ymin < 0.02) { ymin -= 0.01; ymax += 0.01; }  // a still joint: a flat line, not noise
  if (xmax - xmin < 1e-9) { xmax = xmin + 1; }
  const pad = (ymax - ymin) * 0.08;
  ymin -= pad; ymax += pad;
  const px = x => left + (x - xmin) / (xmax - xmin) * (W - left - right);
  const py = y => top + (ymax - y) / (ymax - ymin) * (H - top - bottom);
  ctx.fillStyle = '#666';
  ctx.font = '9px sans-serif';
  ctx.fillText(ymax.toFixed(2), 2, top + 8);
  ctx.fillText(ymin.toFixed(2), 2, H - bottom - 1);
  for (const s of series) {
    ctx.strokeStyle = s.color;
    ctx.lineWidth = s.width || 1.5;
    ctx.setLineDash(s.dash || []);
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < s.ys.length; i++) {
      const y = s.ys[i];
      if (y === null || !isFinite(y)) { pen = false; continue; }
      if (pen) ctx.lineTo(px(s.xs[i]), py(y)); else ctx.moveTo(px(s.xs[i]), py(y));
      pen = true;
    }
    ctx.stroke();
  }
  ctx.setLineDash([]);
}
