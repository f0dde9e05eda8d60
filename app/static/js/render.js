// The Render action: post the editor's request, show the spinner and the status line, put a
// 422's field errors into the editor, then the result and the viewer.
import { postRender } from './api.js';
import { showResult } from './result.js';
import { state } from './state.js';
import { $ } from './util.js';
import { loadViewer } from './viewpanel.js';

let tick = null;

export function setStatus(kind, text) {
  const el = $('#status');
  el.dataset.kind = kind;
  el.textContent = text;
}

function setProgressNote(text) {
  $('#progress-note').textContent = text;
}

function showProgress(on) {
  $('#progress').hidden = !on;
  $('#render-btn').disabled = on;
  clearInterval(tick);
  if (on) {
    const t0 = performance.now();
    const show = () => {
      $('#elapsed').textContent = `${((performance.now() - t0) / 1000).toFixed(1)} s`;
    };
    show();
    tick = setInterval(show, 100);
  }
}

export function cancelRender() {
  state.rendering?.controller.abort();
}

export async function render(form) {
  if (state.rendering) return;
  const editor = form.editor;
  const doc = editor.syntax ? null : form.currentDoc();
  if (!doc) {
    if (editor.syntax) {
      editor.jumpTo(editor.problems[0]);
      setStatus('error', 'The JSON has a syntax error: fix it first (shown in the editor).');
    } else setStatus('error', 'The request must be a JSON object.');
    state.renders++;
    return;
  }
  const controller = new AbortController();
  state.rendering = { controller };
  state.lastError = null;
  setStatus('busy', 'Rendering…');
  setProgressNote('');
  showProgress(true);
  try {
    const res = await postRender(doc, controller.signal, setProgressNote);
    if (!res.ok) {
      state.lastError = res.problem;
      const errors = Array.isArray(res.problem.errors) ? res.problem.errors : [];
      editor.setFieldErrors(errors);
      $('#result').classList.add('stale'); // what is shown is not this request's
      setStatus('error', `${res.status} ${res.problem.title}: ${res.problem.detail ?? ''}`);
      return;
    }
    editor.clearFieldErrors();
    $('#result').classList.remove('stale');
    state.lastInfo = res.info;
    state.lastDoc = structuredClone(doc);
    const built = await showResult(res.info, doc, controller.signal);
    setStatus('ok', `Rendered ${res.info.size}² in ${res.info.render_ms.toFixed(1)} ms (${res.info.cache}).`);
    loadViewer(res.info, doc, built);
  } catch (err) {
    if (err.name === 'AbortError') setStatus('idle', 'Cancelled.');
    else {
      state.lastError = { title: 'Network error', detail: String(err.message || err) };
      setStatus('error', `Could not reach the service: ${err.message || err}`);
    }
  } finally {
    state.rendering = null;
    state.renders++;
    showProgress(false);
  }
}
