// The preview page: wires the scene editor and its form, the Render action, the result and
// the WebGL2 probe viewer with the seam comparison. Each concern is a module of its own.
import { JsonEditor } from './editor.js';
import { RequestForm } from './form.js';
import { HdrPanel } from './hdr.js';
import { installHooks } from './hooks.js';
import { stringify } from './jsonpos.js';
import { cancelRender, render, setStatus } from './render.js';
import { ordered } from './requestdoc.js';
import { state } from './state.js';
import { UploadPanel } from './upload.js';
import { $, $$ } from './util.js';
import { bindViewerControls } from './viewpanel.js';
import { setViewerStatus } from './viewstatus.js';
import { Viewer } from './viewer.js';

async function loadExamples() {
  const r = await fetch('/preview/examples.json');
  state.examples = await r.json();
  const select = $('#example-select');
  for (const ex of state.examples) {
    const o = document.createElement('option');
    o.value = ex.id;
    o.textContent = ex.title;
    select.appendChild(o);
  }
}

function pickExample(editor, id) {
  const ex = state.examples.find((e) => e.id === id);
  if (!ex) return;
  editor.setText(stringify(ordered(ex.request)));
  $('#example-select').value = id;
}

async function showServer() {
  try {
    const r = await fetch('/readyz');
    const body = await r.json();
    const workers = body.workers?.length ?? 0;
    $('#server').textContent = `${body.status} · ${workers} worker${workers === 1 ? '' : 's'}${body.renderer ? ` · ${body.renderer}` : ''}`;
    $('#server').dataset.kind = r.ok ? 'ok' : 'error';
  } catch {
    $('#server').textContent = 'service unreachable';
    $('#server').dataset.kind = 'error';
  }
}

function savedRequest() {
  try {
    return localStorage.getItem('cubeprobe.request');
  } catch {
    return null;
  }
}

async function start() {
  const editor = new JsonEditor($('#json-editor'));
  const form = new RequestForm(editor, $('#controls'));
  installHooks(form);
  editor.onrender = () => form.renderProblems();
  editor.onchange = () => {
    form.sync();
    try {
      localStorage.setItem('cubeprobe.request', editor.value);
    } catch {
      // storage may be disabled; the editor works without it
    }
  };
  form.bind();
  const upload = new UploadPanel(form);
  upload.bind();
  new HdrPanel(form).bind();
  $('#api-key').value = sessionStorage.getItem('cubeprobe.apiKey') ?? '';
  $('#api-key').addEventListener('change', (e) => sessionStorage.setItem('cubeprobe.apiKey', e.target.value));
  // Enter in a field must not submit (and reload) the page.
  for (const f of $$('form')) f.addEventListener('submit', (e) => e.preventDefault());
  $('#render-btn').addEventListener('click', () => render(form));
  $('#cancel-btn').addEventListener('click', cancelRender);
  $('#format-btn').addEventListener('click', () => {
    const doc = form.currentDoc();
    if (doc) form.writeDoc(doc);
  });
  $('#example-select').addEventListener('change', (e) => pickExample(editor, e.target.value));
  document.addEventListener('keydown', (e) => {
    if ((e.ctrlKey || e.metaKey) && e.key === 'Enter') {
      e.preventDefault();
      render(form);
    }
  });
  try {
    state.viewer = new Viewer($('#viewer-canvas'), $('#viewer-overlay'));
    bindViewerControls(() => form.currentDoc());
    setViewerStatus('Render a probe to look around inside it.');
  } catch (err) {
    setViewerStatus(`No viewer: ${err.message}`, 'error');
  }
  await loadExamples();
  const saved = savedRequest();
  if (saved) {
    editor.setText(saved);
    $('#example-select').value = '';
  } else pickExample(editor, 'demo');
  showServer();
  upload.showEditorScene();
  document.body.dataset.ready = 'true';
}

start().catch((err) => {
  console.error('preview page failed to start:', err);
  setStatus('error', `The page failed to start: ${err.message}`);
});
