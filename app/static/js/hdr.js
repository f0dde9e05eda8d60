// The HDR background panel: an environment image (.hdr, .exr or 16-bit PNG; equirect or one
// of our cross/strip layouts) by picker, POST /images, and the editor's scene.background set
// to it ({"type": "image", "image": id}, keeping a rotation and intensity already there).
import { postImage } from './api.js';
import { state } from './state.js';
import { $, formatBytes, isObject } from './util.js';

// Browsers give .hdr and .exr no media type: the extension decides, as the service's
// Content-Type rule wants (it checks the magic bytes against it).
const TYPES = { hdr: 'image/vnd.radiance', pic: 'image/vnd.radiance', exr: 'image/x-exr', png: 'image/png' };

export function imageType(file) {
  const ext = file.name.toLowerCase().split('.').pop();
  return TYPES[ext] ?? (Object.values(TYPES).includes(file.type) ? file.type : null);
}

function setStatus(kind, text) {
  const el = $('#hdr-status');
  el.dataset.kind = kind;
  el.textContent = text;
}

// The editor's request with the image as its background (rotation and intensity kept when
// the background already was an image).
export function withImageBackground(doc, info) {
  const d = structuredClone(doc);
  const scene = isObject(d.scene) ? d.scene : {};
  const old = isObject(scene.background) && scene.background.type === 'image' ? scene.background : {};
  scene.background = { type: 'image', image: info.id, rotation: old.rotation ?? 0, intensity: old.intensity ?? 1 };
  d.scene = scene;
  return d;
}

function describe(info) {
  const shape = info.layout === 'equirect' ? 'equirect' : `${info.layout}, faces of ${info.face_size}`;
  return `${info.format.toUpperCase()} ${info.width}×${info.height} (${shape}, ${info.transfer}) · ${formatBytes(info.bytes)}`;
}

function problemText(name, status, problem) {
  const lines = [`${name} was refused: ${status} ${problem.title ?? ''}${problem.detail ? `: ${problem.detail}` : ''}`];
  for (const e of Array.isArray(problem.errors) ? problem.errors : []) {
    const line = `${e.field}: ${e.message}`;
    if (!String(problem.detail ?? '').includes(e.message)) lines.push(line);
  }
  return lines.join('\n');
}

export class HdrPanel {
  constructor(form) {
    this.form = form;
  }

  bind() {
    const input = $('#hdr-file');
    input.addEventListener('change', () => {
      const file = input.files?.[0];
      input.value = ''; // choosing the same file again fires change again
      if (file) this.upload(file);
    });
  }

  async upload(file) {
    if (state.hdr.busy) return;
    state.hdr.busy = true;
    state.hdr.error = null;
    $('#hdr-file').disabled = true;
    try {
      const type = imageType(file);
      if (!type) {
        state.hdr.error = { title: 'Upload', detail: `${file.name}: not a .hdr, .exr or .png file` };
        setStatus('error', state.hdr.error.detail);
        return;
      }
      setStatus('busy', `Uploading ${file.name} (${formatBytes(file.size)}) and decoding it…`);
      const res = await postImage(file, type);
      if (!res.ok) {
        state.hdr.error = { status: res.status, ...res.problem };
        setStatus('error', problemText(file.name, res.status, res.problem));
        return;
      }
      state.hdr.info = res.info;
      const doc = this.form.currentDoc();
      if (!doc) {
        setStatus('error', `Uploaded, but the editor's JSON is broken: set scene.background to {"type": "image", "image": "${res.info.id}"}.`);
        return;
      }
      this.form.writeDoc(withImageBackground(doc, res.info));
      $('#example-select').value = '';
      const stored = res.created ? 'Stored' : 'Already stored';
      setStatus('ok', `${stored}: ${file.name}, ${describe(res.info)}. The editor's scene.background now uses it.`);
    } catch (err) {
      state.hdr.error = { title: 'Upload', detail: String(err.message || err) };
      setStatus('error', `Could not upload: ${err.message || err}`);
    } finally {
      state.hdr.busy = false;
      state.hdr.done++;
      $('#hdr-file').disabled = false;
    }
  }
}
