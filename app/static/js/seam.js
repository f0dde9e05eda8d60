// The seam comparison: the current scene at 8 or 16 texels as `seam: fov` and `seam: none`
// KTX2s, side by side under one camera, labelled with the filtering the viewer applies.
import { fetchStored, postRender } from './api.js';
import { probeFromKtx2 } from './probe.js';
import { variant } from './requestdoc.js';
import { state } from './state.js';
import { $ } from './util.js';
import { setViewerStatus, showMain } from './viewstatus.js';

function splitLabels() {
  const viewer = state.viewer;
  const n = state.split.size;
  let filtering = viewer.perFace ? 'per-face filtering' : 'seamless filtering';
  if (viewer.error) filtering = `|per-face − seamless| ×${viewer.errorGain}`;
  const fix = viewer.correct ? ' · lookup ×(N−1)/N' : ' · no lookup fix';
  return [`seam: fov · ${n}² · ${filtering}${fix}`, `seam: none · ${n}² · ${filtering}`];
}

// `fallbackDoc` is the editor's request, used when nothing has been rendered yet.
export async function loadSplit(fallbackDoc = null) {
  const doc = state.lastDoc ?? fallbackDoc;
  if (!doc) {
    setViewerStatus('Render something first (or fix the JSON).', 'error');
    return;
  }
  const base = variant({ ...doc, size: state.split.size }, { format: 'ktx2' });
  const key = JSON.stringify(base);
  state.split.busy = true;
  setViewerStatus(`Rendering seam: fov and seam: none at ${state.split.size}²…`, 'busy');
  try {
    const probes = await Promise.all(
      ['fov', 'none'].map(async (seam) => {
        const res = await postRender({ ...base, seam });
        if (!res.ok) throw new Error(`${res.status} ${res.problem.detail}`);
        const bytes = await (await fetchStored(res.info.url)).arrayBuffer();
        return probeFromKtx2(bytes, `ktx2 seam ${seam}`);
      }),
    );
    if (!state.split.on) return;
    const labels = splitLabels();
    state.viewer.setProbes(probes.map((probe, i) => ({ probe, label: labels[i] })));
    state.split.key = key;
    setViewerStatus(
      `Left: seam fov, right: seam none, both ${state.split.size}² KTX2, magnified. ` +
        'Per-face filtering shows what hardware without seamless cube filtering does; ' +
        'Seam error ×8 shows how far that strays from seamless filtering.',
      'ok',
    );
  } catch (err) {
    state.viewerError = String(err.message || err);
    setViewerStatus(`Split view: ${state.viewerError}`, 'error');
  } finally {
    state.split.busy = false;
  }
}

// The labels follow the viewer's filtering options.
export function relabel() {
  const viewer = state.viewer;
  if (state.split.on && viewer.views.length === 2) {
    const labels = splitLabels();
    viewer.views.forEach((v, i) => {
      v.label = labels[i];
    });
    viewer.request();
  }
}

export async function setSplit(on, fallbackDoc = null) {
  state.split.on = on;
  $('#opt-split').checked = on;
  $('#viewer').classList.toggle('split', on);
  if (on) await loadSplit(fallbackDoc);
  else showMain();
}
