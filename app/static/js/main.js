// The preview page: scene editor (JSON + form controls kept in sync), render through
// POST /cubemap, the result, and the WebGL2 probe viewer with the seam comparison.
import { JsonEditor } from './editor.js';
import { stringify } from './jsonpos.js';
import { crossBlob, LAYOUTS, probeFromImage, probeFromKtx2 } from './probe.js';
import { Viewer } from './viewer.js';

const $ = (sel, root = document) => root.querySelector(sel);
const $$ = (sel, root = document) => [...root.querySelectorAll(sel)];

// Defaults of renderer.request.RenderRequest for the fields the form shows.
const DEFAULTS = {
  size: 256,
  position: [0, 0, 0],
  seam: 'fov',
  format: 'png',
  layout: 'cross-horizontal',
  pixel: 'rgba8',
  mipmaps: false,
  supercompression: 'none',
  samples: 1,
  exposure: 1,
};
const PNG_ONLY = ['layout'];
const KTX2_ONLY = ['pixel', 'mipmaps', 'supercompression'];
const FORMAT_FIELDS = ['format', 'layout', 'pixel', 'mipmaps', 'supercompression'];
const KEY_ORDER = ['size', 'position', 'near', 'far', 'seam', 'format', 'layout', 'pixel',
  'mipmaps', 'supercompression', 'samples', 'exposure', 'scene'];

const VARIANTS = [
  { label: 'PNG · horizontal cross', patch: { format: 'png', layout: 'cross-horizontal' } },
  { label: 'PNG · vertical cross', patch: { format: 'png', layout: 'cross-vertical' } },
  { label: 'PNG · equirect', patch: { format: 'png', layout: 'equirect' } },
  { label: 'ZIP · six PNG faces', patch: { format: 'png', layout: 'faces' } },
  { label: 'KTX2 · RGBA8 sRGB', patch: { format: 'ktx2' } },
  {
    label: 'KTX2 · RGBA16F, mips, zstd',
    patch: { format: 'ktx2', pixel: 'rgba16f', mipmaps: true, supercompression: 'zstd' },
  },
];

const state = {
  examples: [],
  rendering: null, // { controller, started }
  lastInfo: null,
  lastDoc: null, // the request of the last successful render
  lastError: null,
  viewerBusy: false,
  viewerError: null,
  split: { on: false, size: 8, busy: false, key: null },
  mainProbe: null,
  renders: 0, // finished render attempts (ok, refused or failed)
};

// ----- requests ---------------------------------------------------------------------------

function headers(extra = {}) {
  const h = { ...extra };
  const key = $('#api-key').value.trim();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

async function postRender(doc, signal) {
  for (let attempt = 0; ; attempt++) {
    const r = await fetch('/cubemap', {
      method: 'POST',
      headers: headers({ 'Content-Type': 'application/json', Accept: 'application/json' }),
      body: JSON.stringify(doc),
      signal,
    });
    if (r.status === 201) return { ok: true, info: await r.json() };
    let problem;
    try {
      problem = await r.json();
    } catch {
      problem = { title: r.statusText || 'Error', detail: `HTTP ${r.status}` };
    }
    const retry = Number(r.headers.get('Retry-After'));
    if (r.status === 503 && attempt < 3 && retry > 0) {
      setProgressNote(`${problem.title || 'busy'}: retrying in ${retry} s`);
      await sleep(Math.min(retry, 10) * 1000, signal);
      continue;
    }
    return { ok: false, status: r.status, problem };
  }
}

async function fetchStored(url, signal) {
  const r = await fetch(url, { headers: headers(), signal });
  if (!r.ok) throw new Error(`GET ${url}: HTTP ${r.status}`);
  return r;
}

const sleep = (ms, signal) =>
  new Promise((resolve, reject) => {
    const t = setTimeout(resolve, ms);
    signal?.addEventListener('abort', () => {
      clearTimeout(t);
      reject(new DOMException('aborted', 'AbortError'));
    });
  });

// A copy of `doc` delivered another way: format fields replaced by `patch`.
function variant(doc, patch) {
  const d = structuredClone(doc);
  for (const k of FORMAT_FIELDS) delete d[k];
  return ordered({ ...d, ...patch });
}

function formatOf(doc) {
  return Object.fromEntries(FORMAT_FIELDS.map((k) => [k, doc[k] ?? DEFAULTS[k]]));
}

function sameFormat(a, b) {
  const fa = formatOf(a);
  const fb = formatOf(b);
  if (fa.format !== fb.format) return false;
  const keys = fa.format === 'png' ? ['layout'] : KTX2_ONLY;
  return keys.every((k) => fa[k] === fb[k]);
}

function ordered(doc) {
  const out = {};
  for (const k of KEY_ORDER) if (k in doc) out[k] = doc[k];
  for (const k of Object.keys(doc)) if (!(k in out)) out[k] = doc[k];
  return out;
}

function downloadName(info, doc) {
  const f = formatOf(doc);
  const kind = f.format === 'png' ? f.layout : `${f.pixel}${f.mipmaps ? '-mips' : ''}`;
  return `probe-${info.size}-${kind}-${info.key.slice(0, 12)}.${info.extension}`;
}

// ----- editor and form --------------------------------------------------------------------

let editor;

function currentDoc() {
  return editor.parsed && isObject(editor.parsed.value) ? editor.parsed.value : null;
}

const isObject = (v) => v !== null && typeof v === 'object' && !Array.isArray(v);

function writeDoc(doc) {
  editor.setText(stringify(ordered(doc)), { keepServerErrors: true });
}

function setField(path, value) {
  const doc = currentDoc();
  if (!doc) return;
  const d = structuredClone(doc);
  if (path.startsWith('position.')) {
    const i = Number(path.slice(9));
    const p = Array.isArray(d.position) ? [...d.position] : [...DEFAULTS.position];
    p[i] = value;
    d.position = p;
  } else {
    d[path] = value;
  }
  if (path === 'format') {
    // Fields that do not apply to a format must keep their defaults: leave them out.
    for (const k of value === 'ktx2' ? PNG_ONLY : KTX2_ONLY) delete d[k];
  }
  writeDoc(d);
}

function bindControls() {
  for (const el of $$('[data-field]', $('#controls'))) {
    const path = el.dataset.field;
    const read = () => {
      if (el.type === 'checkbox') return el.checked;
      if (el.type === 'number') return el.value === '' ? undefined : Number(el.value);
      if (el.dataset.type === 'int') return Number(el.value);
      return el.value;
    };
    el.addEventListener(el.type === 'number' ? 'input' : 'change', () => {
      const v = read();
      if (v !== undefined && !Number.isNaN(v)) setField(path, v);
    });
  }
}

function syncControls() {
  const doc = currentDoc();
  const form = $('#controls');
  form.classList.toggle('stale', !doc);
  $('#controls-note').textContent = doc ? '' : 'Fix the JSON to use the form.';
  if (!doc) return;
  const format = doc.format ?? DEFAULTS.format;
  for (const el of $$('[data-field]', form)) {
    const path = el.dataset.field;
    let v;
    if (path.startsWith('position.')) {
      const p = Array.isArray(doc.position) ? doc.position : DEFAULTS.position;
      v = p[Number(path.slice(9))];
    } else v = path in doc ? doc[path] : DEFAULTS[path];
    if (document.activeElement !== el) {
      if (el.type === 'checkbox') el.checked = Boolean(v);
      else el.value = v === undefined || v === null ? '' : String(v);
    }
    const na =
      (format === 'ktx2' && PNG_ONLY.includes(path)) ||
      (format !== 'ktx2' && KTX2_ONLY.includes(path));
    el.disabled = na;
    el.closest('.control')?.classList.toggle('na', na);
    el.closest('.control')?.classList.toggle('explicit', path.split('.')[0] in doc);
  }
}

function renderProblems() {
  const list = $('#problems');
  list.replaceChildren();
  for (const el of $$('.control-error')) {
    el.textContent = '';
    el.closest('.control')?.classList.remove('invalid');
  }
  for (const p of editor.problems) {
    const li = document.createElement('li');
    li.className = `problem ${p.kind}`;
    const where = document.createElement('button');
    where.type = 'button';
    where.className = 'where';
    where.textContent = p.kind === 'syntax' ? 'JSON syntax' : p.path;
    where.addEventListener('click', () => editor.jumpTo(p));
    const msg = document.createElement('span');
    msg.textContent = p.message;
    li.append(where, msg);
    list.appendChild(li);
    if (p.kind === 'field') {
      const top = p.path.split(/[.[]/)[0];
      const target = $(`.control-error[data-for="${top}"]`);
      if (target) {
        target.textContent = p.path === top ? p.message : `${p.path}: ${p.message}`;
        target.closest('.control')?.classList.add('invalid');
      }
    }
  }
  list.hidden = editor.problems.length === 0;
}

// ----- rendering --------------------------------------------------------------------------

let tick = null;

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

async function render() {
  if (state.rendering) return;
  const doc = editor.syntax ? null : currentDoc();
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
    const res = await postRender(doc, controller.signal);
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

function setStatus(kind, text) {
  const el = $('#status');
  el.dataset.kind = kind;
  el.textContent = text;
}

const formatBytes = (n) => {
  if (n < 1024) return `${n} B`;
  if (n < 1 << 20) return `${(n / 1024).toFixed(1)} KiB`;
  return `${(n / (1 << 20)).toFixed(2)} MiB`;
};

let resultUrl = null;

// Returns the probe when it had to build one (KTX2 or companion), else null.
async function showResult(info, doc, signal) {
  let builtProbe = null;
  $('#result').hidden = false;
  $('#result-empty').hidden = true;
  $('#result-key').textContent = info.key;
  $('#result-bytes').textContent = `${formatBytes(info.bytes)} (${info.bytes.toLocaleString('en')} bytes)`;
  $('#result-bytes').dataset.bytes = String(info.bytes);
  $('#result-render-ms').textContent = `${info.render_ms.toFixed(1)} ms render + ${info.encode_ms.toFixed(1)} ms encode`;
  const cache = $('#result-cache');
  cache.textContent = info.cache;
  cache.dataset.cache = info.cache;
  $('#result-what').textContent = [
    `${info.size}²`,
    `seam ${info.seam}`,
    info.format === 'png' ? info.layout : `ktx2 ${info.pixel}`,
    info.content_type,
  ].join(' · ');
  // The picture: the file itself when it is an image, else the faces drawn as a cross.
  let blob;
  const img = $('#result-image');
  if (info.extension === 'png') {
    blob = await (await fetchStored(info.url, signal)).blob();
    img.alt = `${info.layout} of probe ${info.key.slice(0, 12)}`;
  } else {
    let probe;
    if (info.extension === 'ktx2') {
      probe = probeFromKtx2(await (await fetchStored(info.url, signal)).arrayBuffer());
    } else {
      probe = await companionProbe(doc, signal);
    }
    builtProbe = probe;
    blob = await crossBlob(probe);
    img.alt = `faces of probe ${info.key.slice(0, 12)}, drawn as a horizontal cross`;
  }
  if (resultUrl) URL.revokeObjectURL(resultUrl);
  resultUrl = URL.createObjectURL(blob);
  await new Promise((resolve) => {
    img.onload = resolve;
    img.onerror = resolve;
    img.src = resultUrl;
  });
  img.dataset.key = info.key;
  $('#result-caption').textContent =
    info.extension === 'png' ? `${info.layout}, as stored` : 'faces drawn as a horizontal cross';
  renderDownloads(info, doc);
  return builtProbe;
}

function renderDownloads(info, doc) {
  const ul = $('#downloads');
  ul.replaceChildren();
  const add = (label, docFor, ready) => {
    const li = document.createElement('li');
    const a = document.createElement('a');
    a.className = 'download';
    a.textContent = label;
    if (ready) {
      a.href = ready.url;
      a.download = downloadName(ready, docFor);
      a.dataset.ready = 'true';
    } else {
      a.href = '#';
      a.dataset.ready = 'false';
      a.title = 'Renders this variant on first click, then downloads it';
      a.addEventListener('click', async (e) => {
        if (a.dataset.ready === 'true') return;
        e.preventDefault();
        if (a.dataset.busy) return;
        a.dataset.busy = '1';
        const note = document.createElement('span');
        note.className = 'dl-note';
        note.textContent = ' rendering…';
        li.appendChild(note);
        try {
          const res = await postRender(docFor);
          if (!res.ok) {
            note.textContent = ` ${res.status}: ${res.problem.detail}`;
            return;
          }
          a.href = res.info.url;
          a.download = downloadName(res.info, docFor);
          a.dataset.ready = 'true';
          note.textContent = ` ${formatBytes(res.info.bytes)}`;
          a.click();
        } finally {
          delete a.dataset.busy;
        }
      });
    }
    li.appendChild(a);
    if (ready) {
      const size = document.createElement('span');
      size.className = 'dl-note';
      size.textContent = ` ${formatBytes(ready.bytes)} · this result`;
      li.appendChild(size);
    }
    ul.appendChild(li);
  };
  const own = VARIANTS.find((v) => sameFormat(variant(doc, v.patch), doc));
  if (!own) add(`This result (.${info.extension})`, doc, info);
  for (const v of VARIANTS) {
    const d = variant(doc, v.patch);
    add(v.label, d, v === own ? info : null);
  }
}

// ----- viewer -----------------------------------------------------------------------------

let viewer;

async function companionProbe(doc, signal) {
  // Equirect PNGs and face ZIPs are not sliced here: the viewer asks for the same probe as
  // an RGBA8 KTX2 (cached by the service like any render).
  const res = await postRender(variant(doc, { format: 'ktx2' }), signal);
  if (!res.ok) throw new Error(`${res.status} ${res.problem.detail}`);
  return probeFromKtx2(await (await fetchStored(res.info.url, signal)).arrayBuffer(), 'ktx2 (companion)');
}

async function probeFor(info, doc, signal) {
  if (info.extension === 'ktx2') {
    return probeFromKtx2(await (await fetchStored(info.url, signal)).arrayBuffer(), 'ktx2');
  }
  if (info.extension === 'png' && LAYOUTS[info.layout]) {
    const blob = await (await fetchStored(info.url, signal)).blob();
    return probeFromImage(blob, info.layout, info.seam, `png ${info.layout}`);
  }
  return companionProbe(doc, signal);
}

function setViewerStatus(text, kind = 'idle') {
  const el = $('#viewer-status');
  el.textContent = text;
  el.dataset.kind = kind;
}

function describeProbe(p) {
  const levels = p.levels.length;
  return `${p.size}² ${p.pixel} · seam ${p.seam} · ${levels} level${levels > 1 ? 's' : ''} · from ${p.source}`;
}

async function loadViewer(info, doc, built = null) {
  state.viewerBusy = true;
  state.viewerError = null;
  setViewerStatus('Loading probe…', 'busy');
  try {
    const probe = built ?? (await probeFor(info, doc));
    state.mainProbe = probe;
    state.viewerKey = info.key;
    if (state.split.on) await loadSplit();
    else showMain();
  } catch (err) {
    state.viewerError = String(err.message || err);
    setViewerStatus(`Viewer: ${state.viewerError}`, 'error');
  } finally {
    state.viewerBusy = false;
  }
}

function showMain() {
  if (!state.mainProbe) return;
  viewer.setProbes([{ probe: state.mainProbe, label: '' }]);
  setViewerStatus(describeProbe(state.mainProbe), 'ok');
}

function splitLabels() {
  const n = state.split.size;
  let filtering = viewer.perFace ? 'per-face filtering' : 'seamless filtering';
  if (viewer.error) filtering = `|per-face − seamless| ×${viewer.errorGain}`;
  const fix = viewer.correct ? ' · lookup ×(N−1)/N' : ' · no lookup fix';
  return [`seam: fov · ${n}² · ${filtering}${fix}`, `seam: none · ${n}² · ${filtering}`];
}

async function loadSplit() {
  const doc = state.lastDoc ?? currentDoc();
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
    viewer.setProbes(probes.map((probe, i) => ({ probe, label: labels[i] })));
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

function bindViewerControls() {
  for (const r of $$('input[name="view-mode"]')) {
    r.addEventListener('change', () => viewer.set({ mode: r.value }));
  }
  $('#opt-perface').addEventListener('change', (e) => {
    viewer.set({ perFace: e.target.checked });
    relabel();
  });
  $('#opt-correct').addEventListener('change', (e) => {
    viewer.set({ correct: e.target.checked });
    relabel();
  });
  $('#opt-error').addEventListener('change', (e) => {
    viewer.set({ error: e.target.checked });
    relabel();
  });
  $('#opt-nearest').addEventListener('change', (e) => viewer.set({ nearest: e.target.checked }));
  $('#opt-labels').addEventListener('change', (e) => viewer.set({ labels: e.target.checked }));
  $('#opt-exposure').addEventListener('input', (e) => {
    const ev = Number(e.target.value);
    $('#opt-exposure-value').textContent = `${ev >= 0 ? '+' : ''}${ev.toFixed(1)} EV`;
    viewer.set({ exposure: 2 ** ev });
  });
  $('#opt-split').addEventListener('change', (e) => setSplit(e.target.checked));
  $('#opt-split-size').addEventListener('change', (e) => {
    state.split.size = Number(e.target.value);
    if (state.split.on) loadSplit();
  });
  for (const b of $$('[data-look]')) {
    b.addEventListener('click', () => viewer.lookAt(b.dataset.look.split(',').map(Number)));
  }
  $('#view-reset').addEventListener('click', () => {
    viewer.set({ yaw: 0, pitch: 0, fov: 75 });
  });
}

function relabel() {
  if (state.split.on && viewer.views.length === 2) {
    const labels = splitLabels();
    viewer.views.forEach((v, i) => {
      v.label = labels[i];
    });
    viewer.request();
  }
}

async function setSplit(on) {
  state.split.on = on;
  $('#opt-split').checked = on;
  $('#viewer').classList.toggle('split', on);
  if (on) await loadSplit();
  else showMain();
}

// ----- start ------------------------------------------------------------------------------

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

function pickExample(id) {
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

async function start() {
  editor = new JsonEditor($('#json-editor'));
  editor.onrender = renderProblems;
  editor.onchange = () => {
    syncControls();
    try {
      localStorage.setItem('cubeprobe.request', editor.value);
    } catch {
      // storage may be disabled; the editor works without it
    }
  };
  bindControls();
  $('#api-key').value = sessionStorage.getItem('cubeprobe.apiKey') ?? '';
  $('#api-key').addEventListener('change', (e) => sessionStorage.setItem('cubeprobe.apiKey', e.target.value));
  // Enter in a field must not submit (and reload) the page.
  for (const form of $$('form')) form.addEventListener('submit', (e) => e.preventDefault());
  $('#render-btn').addEventListener('click', render);
  $('#cancel-btn').addEventListener('click', () => state.rendering?.controller.abort());
  $('#format-btn').addEventListener('click', () => {
    const doc = currentDoc();
    if (doc) writeDoc(doc);
  });
  $('#example-select').addEventListener('change', (e) => pickExample(e.target.value));
  document.addEventListener('keydown', (e) => {
    if ((e.ctrlKey || e.metaKey) && e.key === 'Enter') {
      e.preventDefault();
      render();
    }
  });
  try {
    viewer = new Viewer($('#viewer-canvas'), $('#viewer-overlay'));
    bindViewerControls();
    setViewerStatus('Render a probe to look around inside it.');
  } catch (err) {
    setViewerStatus(`No viewer: ${err.message}`, 'error');
  }
  await loadExamples();
  const saved = (() => {
    try {
      return localStorage.getItem('cubeprobe.request');
    } catch {
      return null;
    }
  })();
  if (saved) {
    editor.setText(saved);
    $('#example-select').value = '';
  } else pickExample('demo');
  showServer();
  document.body.dataset.ready = 'true';
}

// Hooks for tests and for people poking at the page from the console.
window.cubeprobeViewer = {
  lookAt: (d) => viewer.lookAt(d),
  setFov: (deg) => viewer.set({ fov: deg }),
  setMode: (mode) => viewer.set({ mode }),
  setError: (on) => {
    $('#opt-error').checked = on;
    viewer.set({ error: on });
    relabel();
  },
  setPerFace: (on) => {
    $('#opt-perface').checked = on;
    viewer.set({ perFace: on });
    relabel();
  },
  setSplit: (on, size) => {
    if (size) {
      state.split.size = size;
      $('#opt-split-size').value = String(size);
    }
    return setSplit(on);
  },
  read: (x, y, w, h) => Array.from(viewer.read(x, y, w, h)),
  // The same pixels as base64 (RGBA, rows top first): quicker to move out of the page.
  readBase64: (x, y, w, h) => {
    const bytes = viewer.read(x, y, w, h);
    let text = '';
    for (let i = 0; i < bytes.length; i += 0x8000) {
      text += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
    }
    return btoa(text);
  },
  viewports: () => viewer.viewports(),
  state: () => ({
    mode: viewer.mode,
    yaw: viewer.yaw,
    pitch: viewer.pitch,
    fov: viewer.fov,
    perFace: viewer.perFace,
    errorView: viewer.error,
    frames: viewer.frames,
    width: viewer.canvas.width,
    height: viewer.canvas.height,
    busy: state.viewerBusy || state.split.busy,
    error: state.viewerError,
    split: state.split.on && viewer.views.length === 2,
    key: state.viewerKey ?? null,
    probes: viewer.views.map((v) => ({
      size: v.probe.size,
      seam: v.probe.seam,
      pixel: v.probe.pixel,
      levels: v.probe.levels.length,
      source: v.probe.source,
    })),
  }),
};
window.cubeprobePage = {
  state: () => ({
    rendering: Boolean(state.rendering),
    renders: state.renders,
    info: state.lastInfo,
    error: state.lastError,
    problems: editor ? editor.problems.map(({ kind, path, message }) => ({ kind, path, message })) : [],
  }),
};

start().catch((err) => {
  console.error('preview page failed to start:', err);
  setStatus('error', `The page failed to start: ${err.message}`);
});
