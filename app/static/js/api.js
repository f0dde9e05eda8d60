// Calls to the service: headers (the API key), POST /cubemap with its 503 retries, stored
// files, and problem+json answers read into { title, detail, errors }.
import { $, sleep } from './util.js';

export function headers(extra = {}) {
  const h = { ...extra };
  const key = $('#api-key').value.trim();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

// The problem+json body of a failed answer, or one made up from the status line.
export async function readProblem(r) {
  try {
    const problem = await r.json();
    if (problem && typeof problem === 'object') return problem;
  } catch {
    // not JSON (a proxy's HTML page, an empty body): fall through
  }
  return { title: r.statusText || 'Error', detail: `HTTP ${r.status}` };
}

// { ok: true, info } or { ok: false, status, problem }. A 503 with Retry-After is retried up
// to three times; onRetry(text) is told about each wait.
export async function postRender(doc, signal, onRetry = () => {}) {
  for (let attempt = 0; ; attempt++) {
    const r = await fetch('/cubemap', {
      method: 'POST',
      headers: headers({ 'Content-Type': 'application/json', Accept: 'application/json' }),
      body: JSON.stringify(doc),
      signal,
    });
    if (r.status === 201) return { ok: true, info: await r.json() };
    const problem = await readProblem(r);
    const retry = Number(r.headers.get('Retry-After'));
    if (r.status === 503 && attempt < 3 && retry > 0) {
      onRetry(`${problem.title || 'busy'}: retrying in ${retry} s`);
      await sleep(Math.min(retry, 10) * 1000, signal);
      continue;
    }
    return { ok: false, status: r.status, problem };
  }
}

export async function fetchStored(url, signal) {
  const r = await fetch(url, { headers: headers(), signal });
  if (!r.ok) throw new Error(`GET ${url}: HTTP ${r.status}`);
  return r;
}

// POST of an upload (a scene or an image): { ok: true, created, info } or
// { ok: false, status, problem }.
async function postUpload(path, body, type, signal) {
  const r = await fetch(path, {
    method: 'POST',
    headers: headers({ 'Content-Type': type, Accept: 'application/json' }),
    body,
    signal,
  });
  if (r.status === 200 || r.status === 201) {
    return { ok: true, created: r.status === 201, info: await r.json() };
  }
  return { ok: false, status: r.status, problem: await readProblem(r) };
}

// POST /scenes (a GLB or a self-contained glTF).
export function postScene(body, type, signal) {
  return postUpload('/scenes', body, type, signal);
}

// GET /scenes/{id}: the summary, null when the service does not have it; throws otherwise.
export async function getScene(id, signal) {
  const r = await fetch(`/scenes/${encodeURIComponent(id)}`, { headers: headers(), signal });
  if (r.status === 404) return null;
  if (!r.ok) {
    const problem = await readProblem(r);
    throw new Error(`${r.status} ${problem.title ?? ''}: ${problem.detail ?? ''}`);
  }
  return r.json();
}

// POST /images (an HDR environment).
export function postImage(body, type, signal) {
  return postUpload('/images', body, type, signal);
}
