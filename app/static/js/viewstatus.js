// The line under the viewer, and the main (not split) probe put into the viewer.
import { state } from './state.js';
import { $ } from './util.js';

export function setViewerStatus(text, kind = 'idle') {
  const el = $('#viewer-status');
  el.textContent = text;
  el.dataset.kind = kind;
}

function describeProbe(p) {
  const levels = p.levels.length;
  const filter = p.filter ? ` · filter ${p.filter.filter}` : '';
  return `${p.size}² ${p.pixel} · seam ${p.seam} · ${levels} level${levels > 1 ? 's' : ''}${filter} · from ${p.source}`;
}

export function showMain() {
  if (!state.mainProbe) return;
  state.viewer.setProbes([{ probe: state.mainProbe, label: '' }]);
  setViewerStatus(describeProbe(state.mainProbe), 'ok');
}
