// Hooks for tests and for people poking at the page from the console.
import { relabel, setSplit } from './seam.js';
import { state } from './state.js';
import { $ } from './util.js';
import { loadSh, setMode, setRoughness } from './viewpanel.js';

export function installHooks(form) {
  const viewer = () => state.viewer;
  window.cubeprobeViewer = {
    lookAt: (d) => viewer().lookAt(d),
    setFov: (deg) => viewer().set({ fov: deg }),
    setMode: (mode) => setMode(mode),
    setRoughness: (r) => setRoughness(r),
    loadSh: () => loadSh(),
    setError: (on) => {
      $('#opt-error').checked = on;
      viewer().set({ error: on });
      relabel();
    },
    setPerFace: (on) => {
      $('#opt-perface').checked = on;
      viewer().set({ perFace: on });
      relabel();
    },
    setSplit: (on, size) => {
      if (size) {
        state.split.size = size;
        $('#opt-split-size').value = String(size);
      }
      return setSplit(on, form.currentDoc());
    },
    read: (x, y, w, h) => Array.from(viewer().read(x, y, w, h)),
    // The same pixels as base64 (RGBA, rows top first): quicker to move out of the page.
    readBase64: (x, y, w, h) => {
      const bytes = viewer().read(x, y, w, h);
      let text = '';
      for (let i = 0; i < bytes.length; i += 0x8000) {
        text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
      }
      return btoa(text);
    },
    viewports: () => viewer().viewports(),
    state: () => {
      const v = viewer();
      return {
        mode: v.mode,
        yaw: v.yaw,
        pitch: v.pitch,
        fov: v.fov,
        perFace: v.perFace,
        errorView: v.error,
        frames: v.frames,
        width: v.canvas.width,
        height: v.canvas.height,
        busy: state.viewerBusy || state.split.busy || state.sh.busy,
        roughness: v.roughness,
        sh: { loaded: Boolean(v.sh), key: state.sh.key, forKey: state.sh.forKey, error: state.sh.error },
        error: state.viewerError,
        split: state.split.on && v.views.length === 2,
        key: state.viewerKey ?? null,
        probes: v.views.map((view) => ({
          size: view.probe.size,
          seam: view.probe.seam,
          pixel: view.probe.pixel,
          levels: view.probe.levels.length,
          source: view.probe.source,
          filter: view.probe.filter?.filter ?? null,
        })),
      };
    },
  };
  window.cubeprobePage = {
    state: () => ({
      rendering: Boolean(state.rendering),
      renders: state.renders,
      info: state.lastInfo,
      error: state.lastError,
      upload: { ...state.upload },
      hdr: { ...state.hdr },
      problems: form.editor.problems.map(({ kind, path, message }) => ({ kind, path, message })),
    }),
  };
}
