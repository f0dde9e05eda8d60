// Pointer and wheel input on the viewer's overlay canvas: drag to look around (grab the sky),
// wheel to zoom the field of view, double click to reset it.

const clampN = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

export function bindInput(viewer) {
  const c = viewer.overlay;
  let drag = null;
  c.addEventListener('pointerdown', (e) => {
    c.setPointerCapture(e.pointerId);
    drag = { x: e.clientX, y: e.clientY, yaw: viewer.yaw, pitch: viewer.pitch };
    c.classList.add('dragging');
  });
  c.addEventListener('pointermove', (e) => {
    if (!drag) return;
    // Grab the sky: a drag moves the picture with the pointer, at the view's scale.
    const perPixel = viewer.fov / Math.max(1, c.clientHeight);
    const sign = viewer.mode === 'sky' ? 1 : -1;
    viewer.yaw = drag.yaw - sign * (e.clientX - drag.x) * perPixel;
    viewer.pitch = clampN(drag.pitch + sign * (e.clientY - drag.y) * perPixel, -90, 90);
    viewer.request();
  });
  const end = (e) => {
    if (drag && c.hasPointerCapture(e.pointerId)) c.releasePointerCapture(e.pointerId);
    drag = null;
    c.classList.remove('dragging');
  };
  c.addEventListener('pointerup', end);
  c.addEventListener('pointercancel', end);
  c.addEventListener(
    'wheel',
    (e) => {
      e.preventDefault();
      viewer.set({ fov: viewer.fov * Math.exp(e.deltaY * 0.001) });
    },
    { passive: false },
  );
  c.addEventListener('dblclick', () => viewer.set({ fov: 75 }));
}
