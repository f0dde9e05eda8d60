// The glTF upload panel: files by picker or drag and drop, packed in the page (gltfpack.js),
// POST /scenes, what it answered, and the id put into the editor's scene with the probe at
// the front (+Z) of the scene's bounds, outside the geometry.
import { getScene, postScene } from './api.js';
import { droppedEntries, PackError, packScene, pickedEntries } from './gltfpack.js';
import { state } from './state.js';
import { $, formatBytes, isObject } from './util.js';

const round = (v) => Number(v.toPrecision(6));
const vec = (v) => `[${v.map((c) => round(c)).join(', ')}]`;

function setUploadStatus(kind, text) {
  const el = $('#gltf-status');
  el.dataset.kind = kind;
  el.textContent = text;
}

function fact(dl, name, value) {
  const dt = document.createElement('dt');
  dt.textContent = name;
  const dd = document.createElement('dd');
  dd.textContent = value;
  dd.dataset.fact = name;
  dl.append(dt, dd);
}

function showInfo(info, pack) {
  const dl = $('#gltf-facts');
  dl.replaceChildren();
  fact(dl, 'id', info.id);
  fact(dl, 'file', `${pack.name} · ${formatBytes(info.bytes)}${pack.packed.length ? ` (packed with ${pack.packed.join(', ')})` : ''}`);
  fact(dl, 'triangles', info.triangles.toLocaleString('en'));
  for (const k of ['nodes', 'meshes', 'materials', 'textures', 'lights']) {
    if (k in info) fact(dl, k, String(info[k]));
  }
  if (info.bounds?.min && info.bounds?.max) {
    fact(dl, 'bounds', `${vec(info.bounds.min)} … ${vec(info.bounds.max)} m`);
  }
  if (info.extensions_used?.length) fact(dl, 'extensions', info.extensions_used.join(', '));
  if (pack.unused.length) fact(dl, 'not used', pack.unused.join(', '));
  dl.hidden = false;
  const ul = $('#gltf-warnings');
  ul.replaceChildren();
  for (const w of info.warnings ?? []) {
    const li = document.createElement('li');
    li.textContent = w;
    ul.appendChild(li);
  }
  ul.hidden = !(info.warnings ?? []).length;
}

function clearInfo() {
  $('#gltf-facts').hidden = true;
  $('#gltf-warnings').hidden = true;
}

// A problem+json answer, plainly: its status, title and detail, then its field errors.
// (Field errors that only repeat the detail are left out.)
function problemText(name, status, problem) {
  const head = `${name} was refused: ${status} ${problem.title ?? ''}`.trim();
  const lines = [problem.detail ? `${head}: ${problem.detail}` : head];
  for (const e of Array.isArray(problem.errors) ? problem.errors : []) {
    const line = `${e.field ?? ''}${e.field ? ': ' : ''}${e.message ?? ''}`;
    if (line && !String(problem.detail ?? '').includes(line)) lines.push(line);
  }
  return lines.join('\n');
}

export function centreOf(bounds) {
  const ok = (v) => Array.isArray(v) && v.length === 3 && v.every(Number.isFinite);
  if (!bounds || !ok(bounds.min) || !ok(bounds.max)) return null;
  if (bounds.min.some((c, i) => c > bounds.max[i])) return null; // an empty scene
  return bounds.min.map((c, i) => (c + bounds.max[i]) / 2);
}

// Where the probe goes after an upload: the bounds' centre is inside most closed models
// (DamagedHelmet), so in front of them instead, on the +Z side (glTF's front) at the
// bounding sphere's radius and half as much again (at least 0.1 m beyond it): outside the
// box whatever the model, at the centre's height.
export function probeOutside(bounds) {
  const c = centreOf(bounds);
  if (!c) return null;
  const r = Math.hypot(...bounds.max.map((v, i) => (v - bounds.min[i]) / 2));
  return [round(c[0]), round(c[1]), round(c[2] + r + Math.max(0.5 * r, 0.1))];
}

// The editor's request with the uploaded scene in it: scene.gltf = id, the probe outside
// the bounds (probeOutside); the editor's objects are dropped unless asked to keep them.
export function withScene(doc, info, keepObjects) {
  const d = structuredClone(doc);
  const scene = isObject(d.scene) ? d.scene : {};
  if (!keepObjects) delete scene.objects;
  // The long form keeps its `lights` choice; its scene index belonged to the previous file.
  if (isObject(scene.gltf)) {
    scene.gltf = { ...scene.gltf, id: info.id };
    delete scene.gltf.scene;
  } else scene.gltf = info.id;
  d.scene = scene;
  const outside = probeOutside(info.bounds);
  if (outside) d.position = outside;
  return d;
}

export class UploadPanel {
  constructor(form) {
    this.form = form;
    this.controller = null;
  }

  bind() {
    const zone = $('#gltf-drop');
    const input = $('#gltf-files');
    input.addEventListener('change', () => {
      const entries = pickedEntries(input.files);
      input.value = ''; // choosing the same file again fires change again
      if (entries.length) this.upload(entries);
    });
    zone.addEventListener('dragover', (e) => {
      e.preventDefault();
      e.dataTransfer.dropEffect = 'copy';
      zone.classList.add('over');
    });
    zone.addEventListener('dragleave', () => zone.classList.remove('over'));
    zone.addEventListener('drop', (e) => {
      e.preventDefault();
      zone.classList.remove('over');
      // The items are only readable during the event: collect them now, upload after.
      droppedEntries(e.dataTransfer).then((entries) => this.upload(entries), (err) => this.fail(err));
    });
    // A file dropped beside the zone must not replace the page (and lose the edits).
    for (const type of ['dragover', 'drop']) {
      window.addEventListener(type, (e) => {
        if (e.dataTransfer?.types.includes('Files') && !zone.contains(e.target)) e.preventDefault();
      });
    }
    $('#gltf-cancel').addEventListener('click', () => this.controller?.abort());
  }

  fail(err, kind = 'error') {
    state.upload.error = { title: 'Upload', detail: String(err.message || err) };
    setUploadStatus(kind, String(err.message || err));
  }

  async upload(entries) {
    if (state.upload.busy) return;
    state.upload.busy = true;
    state.upload.error = null;
    $('#gltf-files').disabled = true;
    clearInfo();
    $('#gltf-cancel').hidden = false;
    this.controller = new AbortController();
    try {
      setUploadStatus('busy', `Reading ${entries.length} file${entries.length > 1 ? 's' : ''}…`);
      const pack = await packScene(entries);
      setUploadStatus('busy', `Uploading ${pack.name} (${formatBytes(pack.body.size)}) and validating it…`);
      const res = await postScene(pack.body, pack.type, this.controller.signal);
      if (!res.ok) {
        state.upload.error = { status: res.status, ...res.problem };
        setUploadStatus('error', problemText(pack.name, res.status, res.problem));
        return;
      }
      state.upload.info = res.info;
      showInfo(res.info, pack);
      if (!this.useScene(res.info)) return;
      const stored = res.created ? 'Stored' : 'Already stored';
      let note = `${stored}: ${pack.name}. The editor's scene now uses it (scene.gltf), the probe in front of it, outside its bounds.`;
      if (!res.info.lights && !this.form.currentDoc()?.scene?.lights?.length) {
        note += ' The file has no lights: add some to scene.lights, or raise scene.ambient.';
      }
      setUploadStatus('ok', note);
    } catch (err) {
      if (err.name === 'AbortError') this.fail(new Error('Upload cancelled.'), 'idle');
      else if (err instanceof PackError) this.fail(err);
      else this.fail(new Error(`Could not upload: ${err.message || err}`));
    } finally {
      state.upload.busy = false;
      state.upload.done++;
      $('#gltf-files').disabled = false;
      $('#gltf-cancel').hidden = true;
      this.controller = null;
    }
  }

  // On load: what the editor's scene.gltf names, if anything (a saved request survives a
  // reload; its scene may have been evicted or deleted since).
  async showEditorScene() {
    const ref = this.form.currentDoc()?.scene?.gltf;
    const id = typeof ref === 'string' ? ref : isObject(ref) ? ref.id : null;
    if (typeof id !== 'string' || !/^[0-9a-f]{64}$/.test(id)) return;
    try {
      const info = await getScene(id);
      if (!info) {
        setUploadStatus('error', `The editor's scene.gltf names a scene this service does not have (${id.slice(0, 12)}…): upload the file again.`);
        return;
      }
      state.upload.info = info;
      showInfo(info, { name: 'stored scene', packed: [], unused: [] });
      setUploadStatus('ok', "The editor's scene uses this stored scene (scene.gltf).");
    } catch (err) {
      setUploadStatus('error', `Could not read the editor's scene: ${err.message || err}`);
    }
  }

  useScene(info) {
    const doc = this.form.currentDoc();
    if (!doc) {
      // Broken JSON: the id is shown above; the editor is left for the user to fix.
      setUploadStatus('error', `Uploaded, but the editor's JSON is broken: put "gltf": "${info.id}" into its scene.`);
      return false;
    }
    this.form.writeDoc(withScene(doc, info, $('#gltf-keep-objects').checked));
    $('#example-select').value = '';
    return true;
  }
}
