// The viewer panel: loading a result's probe into the WebGL2 viewer and its toolbar.
import { probeFor } from './result.js';
import { loadSplit, relabel, setSplit } from './seam.js';
import { state } from './state.js';
import { $, $$ } from './util.js';
import { setViewerStatus, showMain } from './viewstatus.js';

export async function loadViewer(info, doc, built = null) {
  state.viewerBusy = true;
  state.viewerError = null;
  setViewerStatus('Loading probe…', 'busy');
  try {
    const probe = built ?? (await probeFor(info, doc));
    state.mainProbe = probe;
    state.viewerKey = info.key;
    if (state.split.on) await loadSplit(doc);
    else showMain();
  } catch (err) {
    state.viewerError = String(err.message || err);
    setViewerStatus(`Viewer: ${state.viewerError}`, 'error');
  } finally {
    state.viewerBusy = false;
  }
}

// `currentDoc()` is the editor's request (for the split view before any render).
export function bindViewerControls(currentDoc) {
  const viewer = state.viewer;
  for (const r of $$('input[name="view-mode"]')) {
    r.addEventListener('change', () => viewer.set({ mode: r.value }));
  }
  const relabelling = (option) => (e) => {
    viewer.set({ [option]: e.target.checked });
    relabel();
  };
  $('#opt-perface').addEventListener('change', relabelling('perFace'));
  $('#opt-correct').addEventListener('change', relabelling('correct'));
  $('#opt-error').addEventListener('change', relabelling('error'));
  $('#opt-nearest').addEventListener('change', (e) => viewer.set({ nearest: e.target.checked }));
  $('#opt-labels').addEventListener('change', (e) => viewer.set({ labels: e.target.checked }));
  $('#opt-exposure').addEventListener('input', (e) => {
    const ev = Number(e.target.value);
    $('#opt-exposure-value').textContent = `${ev >= 0 ? '+' : ''}${ev.toFixed(1)} EV`;
    viewer.set({ exposure: 2 ** ev });
  });
  $('#opt-split').addEventListener('change', (e) => setSplit(e.target.checked, currentDoc()));
  $('#opt-split-size').addEventListener('change', (e) => {
    state.split.size = Number(e.target.value);
    if (state.split.on) loadSplit(currentDoc());
  });
  for (const b of $$('[data-look]')) {
    b.addEventListener('click', () => viewer.lookAt(b.dataset.look.split(',').map(Number)));
  }
  $('#view-reset').addEventListener('click', () => {
    viewer.set({ yaw: 0, pitch: 0, fov: 75 });
  });
}

