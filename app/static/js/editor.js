// The JSON editor: a textarea with line numbers, and a layer beside the text where problems
// are written next to the line they belong to (a syntax error at its character, a 422 field
// error at the key it names). No alerts, and the text stays editable whatever happens.
import { lineColumn, locate, parse } from './jsonpos.js';

const TAB = '  ';

export class JsonEditor {
  constructor(root) {
    this.root = root;
    this.text = root.querySelector('textarea');
    this.gutter = root.querySelector('.gutter-lines');
    this.layers = [...root.querySelectorAll('.layer')];
    this.marks = root.querySelector('.marks');
    this.notes = root.querySelector('.notes');
    this.problems = []; // [{ kind: 'syntax' | 'field', message, path?, pos?, value? }]
    this.parsed = null; // { value, spans } of the current text, or null
    this.syntax = null; // JsonSyntaxError of the current text, or null
    this.onchange = null; // (editor) => void, after each parse
    this.onrender = null; // (editor) => void, whenever the problems shown change
    this._measure();
    this.text.addEventListener('input', () => this._changed());
    this.text.addEventListener('scroll', () => this._scrolled());
    this.text.addEventListener('keydown', (e) => this._key(e));
    new ResizeObserver(() => this._measure()).observe(this.text);
  }

  get value() {
    return this.text.value;
  }

  // Replace the text, keeping the caret and scroll position near where they were.
  setText(value, { keepServerErrors = false } = {}) {
    if (value === this.text.value) return;
    const { selectionStart: caret, scrollTop } = this.text;
    this.text.value = value;
    this.text.setSelectionRange(Math.min(caret, value.length), Math.min(caret, value.length));
    this.text.scrollTop = scrollTop;
    this._changed({ keepServerErrors });
  }

  // Server-side field errors [{ field, message }] (the 422 body's `errors`).
  setFieldErrors(errors) {
    const spans = this.parsed ? this.parsed.spans : new Map();
    this.problems = this.problems.filter((p) => p.kind !== 'field');
    for (const e of errors) {
      const at = locate(spans, e.field);
      this.problems.push({
        kind: 'field',
        path: e.field,
        message: e.message,
        // What the field held when the server complained: editing it clears the error.
        value: at.exact ? this.text.value.slice(at.span.start, at.span.end) : undefined,
      });
    }
    this._render();
  }

  clearFieldErrors() {
    this.setFieldErrors([]);
  }

  fieldProblems() {
    return this.problems.filter((p) => p.kind === 'field');
  }

  jumpTo(problem) {
    const pos = this._position(problem);
    if (pos == null) return;
    this.text.focus();
    this.text.setSelectionRange(pos.start, pos.end);
    const line = lineColumn(this.text.value, pos.start).line;
    const top = (line - 1) * this.lineHeight;
    if (top < this.text.scrollTop || top > this.text.scrollTop + this.text.clientHeight - 40) {
      this.text.scrollTop = Math.max(0, top - this.text.clientHeight / 3);
    }
  }

  // ----- internals ----------------------------------------------------------------------

  _measure() {
    const style = getComputedStyle(this.text);
    this.lineHeight = parseFloat(style.lineHeight) || 20;
    this.padTop = parseFloat(style.paddingTop) || 0;
    this.padLeft = parseFloat(style.paddingLeft) || 0;
    const probe = document.createElement('span');
    probe.textContent = 'M'.repeat(100);
    probe.className = 'measure';
    this.root.appendChild(probe);
    this.charWidth = probe.getBoundingClientRect().width / 100 || 7.8;
    probe.remove();
    this._render();
  }

  _changed({ keepServerErrors = true } = {}) {
    const text = this.text.value;
    try {
      this.parsed = parse(text);
      this.syntax = null;
    } catch (err) {
      if (err.name !== 'JsonSyntaxError') throw err;
      this.parsed = null;
      this.syntax = err;
    }
    this.problems = this.problems.filter((p) => {
      if (p.kind !== 'field') return false;
      if (!keepServerErrors) return false;
      if (!this.parsed) return true; // re-checked once the text parses again
      const at = locate(this.parsed.spans, p.path);
      if (p.value === undefined) return !at.exact; // a missing field, still missing
      return at.exact && text.slice(at.span.start, at.span.end) === p.value;
    });
    if (this.syntax) {
      this.problems.unshift({ kind: 'syntax', message: this.syntax.reason, pos: this.syntax.pos });
    }
    this._render();
    if (this.onchange) this.onchange(this);
  }

  _position(problem) {
    if (problem.kind === 'syntax') return { start: problem.pos, end: problem.pos + 1 };
    if (!this.parsed) return null;
    const at = locate(this.parsed.spans, problem.path);
    return { start: at.span.keyStart, end: at.span.end, exact: at.exact };
  }

  _visualColumn(lineText, col) {
    let v = 0;
    for (let i = 0; i < col && i < lineText.length; i++) v += lineText[i] === '\t' ? 2 : 1;
    return v;
  }

  _render() {
    const lines = this.text.value.split('\n');
    // Gutter: one number per line.
    if (this.gutter.childElementCount !== lines.length) {
      const frag = document.createDocumentFragment();
      for (let i = 1; i <= lines.length; i++) {
        const d = document.createElement('div');
        d.textContent = String(i);
        frag.appendChild(d);
      }
      this.gutter.replaceChildren(frag);
    }
    for (const d of this.gutter.querySelectorAll('.bad')) d.classList.remove('bad');
    const marks = [];
    const notes = [];
    const byLine = new Map();
    for (const p of this.problems) {
      const pos = this._position(p);
      if (!pos) continue;
      const { line, column } = lineColumn(this.text.value, pos.start);
      if (!byLine.has(line)) byLine.set(line, []);
      byLine.get(line).push({ p, column });
    }
    for (const [line, items] of byLine) {
      const lineText = lines[line - 1] ?? '';
      const top = this.padTop + (line - 1) * this.lineHeight;
      const band = document.createElement('div');
      band.className = 'band';
      band.style.top = `${top}px`;
      band.style.height = `${this.lineHeight}px`;
      marks.push(band);
      const gutterLine = this.gutter.children[line - 1];
      if (gutterLine) gutterLine.classList.add('bad');
      for (const { p, column } of items) {
        if (p.kind === 'syntax') {
          const caret = document.createElement('div');
          caret.className = 'caret';
          caret.style.top = `${top}px`;
          caret.style.height = `${this.lineHeight}px`;
          caret.style.left = `${this.padLeft + this._visualColumn(lineText, column - 1) * this.charWidth}px`;
          caret.style.width = `${this.charWidth}px`;
          marks.push(caret);
        }
      }
      const note = document.createElement('div');
      note.className = 'note';
      note.dataset.line = String(line);
      note.style.top = `${top}px`;
      note.style.height = `${this.lineHeight}px`;
      note.style.left = `${this.padLeft + (this._visualColumn(lineText, lineText.length) + 2) * this.charWidth}px`;
      for (const { p } of items) {
        const item = document.createElement('span');
        item.className = `inline-error ${p.kind}`;
        if (p.path) item.dataset.field = p.path;
        item.textContent = p.kind === 'syntax' ? `✖ ${p.message}` : `✖ ${p.path}: ${p.message}`;
        note.appendChild(item);
      }
      notes.push(note);
    }
    this.marks.replaceChildren(...marks);
    this.notes.replaceChildren(...notes);
    this.root.classList.toggle('has-errors', this.problems.length > 0);
    this._scrolled();
    if (this.onrender) this.onrender(this);
  }

  _scrolled() {
    const t = `translate(${-this.text.scrollLeft}px, ${-this.text.scrollTop}px)`;
    for (const layer of this.layers) layer.style.transform = t;
    this.gutter.style.transform = `translateY(${-this.text.scrollTop}px)`;
  }

  _key(e) {
    if (e.key === 'Tab' && !e.ctrlKey && !e.metaKey && !e.altKey) {
      e.preventDefault();
      document.execCommand('insertText', false, TAB);
    }
  }
}
