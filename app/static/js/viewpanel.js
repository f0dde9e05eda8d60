// The viewer panel: loading a result's probe into the WebGL2 viewer and its toolbar.
import { fetchSh, isGgx } from './ibl.js';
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
    state.viewerDoc = structuredClone(doc);
    syncRoughness();
    if (state.viewer.mode === 'diffuse') loadSh();
    if (state.split.on) await loadSplit(doc);
    else showMain();
  } catch (err) {
    state.viewerError = String(err.message || err);
    setViewerStatus(`Viewer: ${state.viewerError}`, 'error');
  } finally {
    state.viewerBusy = false;
  }
}

// The roughness slider applies to a ggx chain only (README, "Image-based lighting").
function syncRoughness() {
  const input = $('#opt-roughness');
  const ggx = isGgx(state.mainProbe);
  input.disabled = !ggx;
  input.title = ggx ? '' : 'Render with filter ggx (KTX2) to sample the chain by roughness';
}

export function setRoughness(r) {
  state.roughness = r;
  $('#opt-roughness').value = String(r);
  $('#opt-roughness-value').textContent = r.toFixed(2);
  state.viewer.set({ roughness: r });
}

// The diffuse sphere's light: the SH of the probe the viewer shows, fetched once per probe.
export async function loadSh() {
  const key = state.viewerKey;
  const sh = state.sh;
  if (!state.viewerDoc || sh.busy || sh.forKey === key) return;
  sh.busy = true;
  sh.error = null;
  state.viewer.set({ sh: null }); // not the last probe's light while this one's loads
  setViewerStatus('Loading the spherical harmonics…', 'busy');
  try {
    const got = await fetchSh(state.viewerDoc);
    if (state.viewerKey !== key) return; // another probe came meanwhile
    sh.forKey = key;
    sh.key = got.key;
    state.viewer.set({ sh: new Float32Array(got.coefficients.flat()) });
    setViewerStatus('Diffuse sphere: a white Lambertian ball lit by the SH of this probe.', 'ok');
  } catch (err) {
    sh.error = String(err.message || err);
    state.viewer.set({ sh: null });
    setViewerStatus(sh.error, 'error');
  } finally {
    sh.busy = false;
    if (state.viewerKey !== key && state.viewer.mode === 'diffuse') loadSh();
  }
}

export function setMode(mode) {
  const radio = $(`input[name="view-mode"][value="${mode}"]`);
  if (radio) radio.checked = true;
  state.viewer.set({ mode });
  if (mode === 'diffuse') loadSh();
}

// `currentDoc()` is the editor's request (for the split view before any render).
export function bindViewerControls(currentDoc) {
  const viewer = state.viewer;
  for (const r of $$('input[name="view-mode"]')) {
    r.addEventListener('change', () => setMode(r.value));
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
  $('#opt-roughness').addEventListener('input', (e) => setRoughness(Number(e.target.value)));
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

