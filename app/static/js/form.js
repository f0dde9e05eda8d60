// The form controls and the JSON editor kept in sync both ways, and the list of problems
// (syntax errors, a 422's field errors) under the editor and beside the controls.
import { stringify } from './jsonpos.js';
import { DEFAULTS, KTX2_ONLY, ordered, PNG_ONLY } from './requestdoc.js';
import { $, $$, isObject } from './util.js';

export class RequestForm {
  constructor(editor, form) {
    this.editor = editor;
    this.form = form;
  }

  // The request as an object, or null while the JSON is broken or not an object.
  currentDoc() {
    const parsed = this.editor.parsed;
    return parsed && isObject(parsed.value) ? parsed.value : null;
  }

  writeDoc(doc) {
    this.editor.setText(stringify(ordered(doc)), { keepServerErrors: true });
  }

  setField(path, value) {
    const doc = this.currentDoc();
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
    if (path === 'filter') {
      if (value === DEFAULTS.filter) delete d.filter;
      // The ggx chain is a KTX2 (all levels in one file): switch the format with it.
      if (value === 'ggx' && d.format !== 'ktx2') {
        d.format = 'ktx2';
        for (const k of PNG_ONLY) delete d[k];
      }
    }
    if (path === 'format') {
      // Fields that do not apply to a format must keep their defaults: leave them out.
      for (const k of value === 'ktx2' ? PNG_ONLY : KTX2_ONLY) delete d[k];
      if (value !== 'ktx2' && d.filter === 'ggx') delete d.filter;
    }
    this.writeDoc(d);
  }

  bind() {
    for (const el of $$('[data-field]', this.form)) {
      const path = el.dataset.field;
      const read = () => {
        if (el.type === 'checkbox') return el.checked;
        if (el.type === 'number') return el.value === '' ? undefined : Number(el.value);
        if (el.dataset.type === 'int') return Number(el.value);
        return el.value;
      };
      el.addEventListener(el.type === 'number' ? 'input' : 'change', () => {
        const v = read();
        if (v !== undefined && !Number.isNaN(v)) this.setField(path, v);
      });
    }
  }

  sync() {
    const doc = this.currentDoc();
    const form = this.form;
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

  renderProblems() {
    const editor = this.editor;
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
}
