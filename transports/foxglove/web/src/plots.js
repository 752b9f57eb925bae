// 2D canvas plots of the side panel: the jerk of the last poses (mean and max over joints,
// with poses the safety layer limited marked) and the segment timeline around the playhead.

function fit(canvas) {
  const r = window.devicePixelRatio || 1;
  const w = Math.floor(canvas.clientWidth * r), h = Math.floor(canvas.clientHeight * r);
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(r, 0, 0, r, 0, 0);
  return { ctx, w: canvas.clientWidth, h: canvas.clientHeight };
}

export function drawJerk(canvas, samples) {
  const { ctx, w, h } = fit(canvas);
  ctx.clearRect(0, 0, w, h);
  const n = 500;
  // The axis follows the 98th percentile, so one spike (a say-now switch) does not flatten
  // the rest; taller values are clipped at the top.
  const sorted = samples.map((s) => s.max).sort((p, q) => p - q);
  let top = Math.max(1, 1.2 * (sorted[Math.floor(0.98 * (sorted.length - 1))] || 0));
  top = Math.pow(10, Math.ceil(Math.log10(top) * 4) / 4); // stable steps of the axis
  const x = (i) => (w * (i + n - samples.length)) / (n - 1);
  const y = (v) => h - 14 - ((h - 22) * Math.min(v, top)) / top;
  ctx.fillStyle = "rgba(224,112,112,0.5)";
  samples.forEach((s, i) => s.limited && ctx.fillRect(x(i) - 1, 0, 2, h));
  const line = (key, color) => {
    ctx.strokeStyle = color;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    samples.forEach((s, i) => (i ? ctx.lineTo(x(i), y(s[key])) : ctx.moveTo(x(i), y(s[key]))));
    ctx.stroke();
  };
  line("max", "#e0a050");
  line("mean", "#5fa8ff");
  ctx.fillStyle = "#7d8796";
  ctx.font = "11px system-ui";
  ctx.fillText(`${top.toPrecision(2)}`, 4, 11);
  const last = samples[samples.length - 1];
  ctx.fillText(last ? `mean ${last.mean.toFixed(1)}  max ${last.max.toFixed(1)}` : "no data", 4, h - 3);
  ctx.fillStyle = "#5fa8ff";
  ctx.fillText("mean", w - 70, h - 3);
  ctx.fillStyle = "#e0a050";
  ctx.fillText("max", w - 32, h - 3);
}

const COLORS = ["#3f6fb0", "#4f9a6a", "#a0704a", "#8a5aa6", "#a6a04a", "#4a9aa6"];

// From 1 s before the playhead to 9 s after it (model frames at fps).
export function drawTimelineBar(canvas, tl, fps) {
  const { ctx, w, h } = fit(canvas);
  ctx.clearRect(0, 0, w, h);
  if (!tl) return;
  const t0 = tl.playhead_frame - fps, span = 10 * fps;
  const x = (f) => ((f - t0) / span) * w;
  ctx.font = "11px system-ui";
  for (const s of tl.segments || []) {
    const a = Math.max(0, x(s.start_frame));
    const b = Math.min(w, s.end_frame == null ? w : x(s.end_frame));
    if (b <= 0 || a >= w) continue;
    ctx.fillStyle = s.idle ? "#3a4250" : COLORS[s.segment_id % COLORS.length];
    ctx.fillRect(a, 4, Math.max(1, b - a - 1), h - 8);
    ctx.fillStyle = "#e6ebf2";
    ctx.save();
    ctx.beginPath();
    ctx.rect(a, 0, b - a - 2, h);
    ctx.clip();
    ctx.fillText(s.text, a + 3, h / 2 + 4);
    ctx.restore();
  }
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(x(tl.playhead_frame), 0, 2, h);
}
