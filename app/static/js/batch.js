// The batch panel: bake the editor's scene on a grid of probes with POST /batches, follow the
// progress on the events stream, download the archive. Self-contained: it reads the page only
// through stable ids (#json-text, #api-key, #problems) and builds its own markup and styles,
// so the page needs just the <script> tag that loads this file.

const $ = (sel, root = document) => root.querySelector(sel);

const state = {
  id: null,
  status: 'idle', // idle | submitting | queued | running | done | failed | cancelled | error
  total: 0,
  done: 0,
  failed: 0,
  cancelled: 0,
  error: null,
  errors: [], // 422 field errors [{ field, message }]
  downloads: 0,
};

const MARKUP = `
  <h2>Batch <small>the scene above, on a grid of probes</small></h2>
  <form class="batch-grid" autocomplete="off">
    <span class="batch-label">min</span>${xyz('min', [-2, 0.5, -2])}
    <span class="batch-label">max</span>${xyz('max', [2, 2, 2])}
    <span class="batch-label">count</span>${xyz('count', [3, 2, 2], true)}
  </form>
  <div class="batch-actions">
    <button type="button" class="batch-submit">Bake grid</button>
    <button type="button" class="batch-cancel" disabled>Cancel</button>
    <button type="button" class="batch-download" disabled>Download archive</button>
  </div>
  <progress class="batch-progress" max="1" value="0"></progress>
  <p class="batch-status" aria-live="polite">Submits the request's scene and options for every grid point.</p>
  <ul class="batch-errors" hidden></ul>`;

function xyz(name, values, integer = false) {
  const step = integer ? '1' : '0.1';
  const min = integer ? ' min="1"' : '';
  return values
    .map(
      (v, i) =>
        `<input type="number" step="${step}"${min} value="${v}" data-grid="${name}.${i}" aria-label="grid ${name} ${'xyz'[i]}">`,
    )
    .join('');
}

function headers(extra = {}) {
  const h = { ...extra };
  const key = $('#api-key')?.value.trim();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

function gridValues(panel) {
  const grid = { min: [0, 0, 0], max: [0, 0, 0], count: [1, 1, 1] };
  for (const input of panel.querySelectorAll('[data-grid]')) {
    const [name, i] = input.dataset.grid.split('.');
    grid[name][Number(i)] = Number(input.value);
  }
  return grid;
}

// The batch body from the editor's request: its scene once, every other field as defaults.
function batchBody(panel) {
  const text = $('#json-text')?.value ?? '{}';
  let doc;
  try {
    doc = JSON.parse(text);
  } catch {
    throw new Error('the request is not valid JSON: fix it in the editor first');
  }
  if (!doc || typeof doc !== 'object' || Array.isArray(doc)) throw new Error('the request must be a JSON object');
  const { scene = {}, position: _position, ...defaults } = doc;
  return { scene, defaults, grid: gridValues(panel) };
}

function show(panel) {
  const progress = $('.batch-progress', panel);
  progress.max = Math.max(1, state.total);
  progress.value = state.done + state.failed + state.cancelled;
  const status = $('.batch-status', panel);
  status.dataset.kind = state.status;
  const counts = state.total ? `${state.done}/${state.total} done${state.failed ? `, ${state.failed} failed` : ''}${state.cancelled ? `, ${state.cancelled} cancelled` : ''}` : '';
  status.textContent = state.error ? `Batch: ${state.error}` : state.id ? `Batch ${state.id.slice(0, 8)}${state.status === 'done' ? '' : ` (${state.status})`}: ${counts}` : status.textContent;
  const ended = ['done', 'failed', 'cancelled'].includes(state.status);
  $('.batch-submit', panel).disabled = ['submitting', 'queued', 'running'].includes(state.status);
  $('.batch-cancel', panel).disabled = !state.id || ended || state.status === 'error';
  $('.batch-download', panel).disabled = !state.id || !(ended || state.done > 0);
  const list = $('.batch-errors', panel);
  list.replaceChildren(
    ...state.errors.map((e) => {
      const li = document.createElement('li');
      li.textContent = e.field ? `${e.field}: ${e.message}` : e.message;
      return li;
    }),
  );
  list.hidden = state.errors.length === 0;
}

function apply(panel, data) {
  Object.assign(state, {
    status: data.status,
    total: data.total,
    done: data.done,
    failed: data.failed,
    cancelled: data.cancelled ?? 0,
  });
  show(panel);
}

// Server-Sent Events over fetch (EventSource cannot send the API key).
async function follow(panel, id) {
  const r = await fetch(`/batches/${id}/events`, { headers: headers() });
  if (!r.ok) throw new Error(`events: HTTP ${r.status}`);
  const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
  let buffer = '';
  for (;;) {
    const { value, done } = await reader.read();
    if (done) break;
    buffer += value;
    let cut;
    while ((cut = buffer.indexOf('\n\n')) >= 0) {
      const block = buffer.slice(0, cut);
      buffer = buffer.slice(cut + 2);
      let event = 'message';
      const data = [];
      for (const line of block.split('\n')) {
        if (line.startsWith('event:')) event = line.slice(6).trim();
        else if (line.startsWith('data:')) data.push(line.slice(5).trimStart());
      }
      if (!data.length || state.id !== id) continue;
      apply(panel, JSON.parse(data.join('\n')));
      if (event === 'end') return;
    }
  }
  // The stream closed early (server restart): the state is still on the server.
  const s = await fetch(`/batches/${id}?limit=0`, { headers: headers() });
  if (s.ok) apply(panel, await s.json());
}

async function submit(panel) {
  Object.assign(state, { id: null, status: 'submitting', total: 0, done: 0, failed: 0, cancelled: 0, error: null, errors: [] });
  show(panel);
  try {
    const body = batchBody(panel);
    const r = await fetch('/batches', {
      method: 'POST',
      headers: headers({ 'Content-Type': 'application/json' }),
      body: JSON.stringify(body),
    });
    const answer = await r.json().catch(() => ({}));
    if (r.status !== 202) {
      Object.assign(state, { status: 'error', error: answer.detail || `HTTP ${r.status}`, errors: answer.errors || [] });
      show(panel);
      return;
    }
    Object.assign(state, { id: answer.id, status: answer.status, total: answer.total });
    show(panel);
    await follow(panel, answer.id);
  } catch (err) {
    Object.assign(state, { status: 'error', error: err.message });
    show(panel);
  }
}

async function cancel(panel) {
  if (!state.id) return;
  const r = await fetch(`/batches/${state.id}`, { method: 'DELETE', headers: headers() });
  if (r.ok) apply(panel, await r.json());
}

async function download(panel) {
  if (!state.id) return;
  const r = await fetch(`/batches/${state.id}/archive`, { headers: headers() });
  if (!r.ok) {
    state.error = `archive: HTTP ${r.status}`;
    show(panel);
    return;
  }
  const url = URL.createObjectURL(await r.blob());
  const a = document.createElement('a');
  a.href = url;
  a.download = `batch-${state.id}.zip`;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
  state.downloads += 1;
}

function mount() {
  const css = document.createElement('link');
  css.rel = 'stylesheet';
  css.href = '/static/css/batch.css';
  document.head.append(css);
  const panel = document.createElement('section');
  panel.id = 'batch-panel';
  panel.className = 'batch-panel';
  panel.setAttribute('aria-label', 'Batch');
  panel.innerHTML = MARKUP;
  const problems = $('#problems');
  if (problems) problems.after(panel);
  else ($('.editor-panel') ?? document.body).append(panel);
  $('form', panel).addEventListener('submit', (e) => e.preventDefault());
  $('.batch-submit', panel).addEventListener('click', () => submit(panel));
  $('.batch-cancel', panel).addEventListener('click', () => cancel(panel));
  $('.batch-download', panel).addEventListener('click', () => download(panel));
  show(panel);
}

// For tests and the console, as window.cubeprobePage is for the rest of the page.
window.cubeprobeBatch = { state: () => structuredClone(state) };

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', mount);
else mount();
