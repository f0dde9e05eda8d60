// The 2D overlay over the probe viewer: axis labels where the six axes are on screen (sky
// view), a gizmo of the world axes in each view's corner, and each view's label.

const AXES = [
  { name: '+X', dir: [1, 0, 0], color: '#ff5a5a' },
  { name: '-X', dir: [-1, 0, 0], color: '#ff5a5a' },
  { name: '+Y', dir: [0, 1, 0], color: '#6bdc6b' },
  { name: '-Y', dir: [0, -1, 0], color: '#6bdc6b' },
  { name: '+Z', dir: [0, 0, 1], color: '#6aa8ff' },
  { name: '-Z', dir: [0, 0, -1], color: '#6aa8ff' },
];

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const RAD = Math.PI / 180;

// rects: the views' viewports (canvas pixels, top left origin); cam: { fwd, right, up }.
export function drawOverlay(overlay, views, rects, cam, { fov, labels, mode }) {
  const ctx = overlay.getContext('2d');
  const dpr = window.devicePixelRatio || 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, overlay.width, overlay.height);
  if (!views.length) return;
  ctx.font = `${Math.round(11 * dpr)}px ui-monospace, "DejaVu Sans Mono", monospace`;
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';
  views.forEach((view, i) => {
    const r = rects[i];
    ctx.save();
    ctx.beginPath();
    ctx.rect(r.x, r.y, r.w, r.h);
    ctx.clip();
    const ty = Math.tan((fov * RAD) / 2);
    const tx = (ty * r.w) / r.h;
    // Axis labels where the six axis directions are on screen (sky view).
    if (labels && mode === 'sky') {
      for (const a of AXES) {
        const z = dot(a.dir, cam.fwd);
        if (z <= 0.05) continue;
        const sx = dot(a.dir, cam.right) / z / tx;
        const sy = dot(a.dir, cam.up) / z / ty;
        if (Math.abs(sx) > 1.2 || Math.abs(sy) > 1.2) continue;
        const px = r.x + ((sx + 1) / 2) * r.w;
        const py = r.y + ((1 - sy) / 2) * r.h;
        pill(ctx, px, py, a.name, a.color, dpr);
      }
    }
    // Gizmo in the bottom-left corner: world axes as seen by the camera.
    const g = 34 * dpr;
    const cx = r.x + g + 12 * dpr;
    const cy = r.y + r.h - g - 12 * dpr;
    ctx.fillStyle = 'rgba(10, 12, 16, 0.55)';
    ctx.beginPath();
    ctx.arc(cx, cy, g + 8 * dpr, 0, 2 * Math.PI);
    ctx.fill();
    const ends = AXES.map((a) => ({
      ...a,
      x: cx + dot(a.dir, cam.right) * g,
      y: cy - dot(a.dir, cam.up) * g,
      z: dot(a.dir, cam.fwd),
    })).sort((p, q) => q.z - p.z); // far first
    for (const e of ends) {
      const positive = e.name[0] === '+';
      ctx.globalAlpha = positive ? 1 : 0.45;
      ctx.strokeStyle = e.color;
      ctx.lineWidth = 2 * dpr;
      if (positive) {
        ctx.beginPath();
        ctx.moveTo(cx, cy);
        ctx.lineTo(e.x, e.y);
        ctx.stroke();
      }
      ctx.fillStyle = e.color;
      ctx.beginPath();
      ctx.arc(e.x, e.y, (positive ? 7 : 4) * dpr, 0, 2 * Math.PI);
      ctx.fill();
      if (positive) {
        ctx.fillStyle = '#0b0d10';
        ctx.fillText(e.name[1], e.x, e.y + 0.5 * dpr);
      }
    }
    ctx.globalAlpha = 1;
    if (view.label) {
      ctx.textAlign = 'left';
      ctx.textBaseline = 'top';
      const w = ctx.measureText(view.label).width;
      ctx.fillStyle = 'rgba(10, 12, 16, 0.7)';
      ctx.fillRect(r.x + 8 * dpr, r.y + 8 * dpr, w + 12 * dpr, 20 * dpr);
      ctx.fillStyle = '#e8ecf2';
      ctx.fillText(view.label, r.x + 14 * dpr, r.y + 12 * dpr);
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
    }
    ctx.restore();
  });
}

function pill(ctx, x, y, text, color, dpr) {
  const w = ctx.measureText(text).width + 10 * dpr;
  const h = 16 * dpr;
  ctx.fillStyle = 'rgba(10, 12, 16, 0.7)';
  ctx.strokeStyle = color;
  ctx.lineWidth = 1.5 * dpr;
  ctx.beginPath();
  ctx.roundRect(x - w / 2, y - h / 2, w, h, h / 2);
  ctx.fill();
  ctx.stroke();
  ctx.fillStyle = color;
  ctx.fillText(text, x, y + 0.5 * dpr);
}
