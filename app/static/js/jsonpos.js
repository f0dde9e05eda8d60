// A strict JSON parser that remembers where every value is, so errors can be shown next to
// the text they name: syntax errors at their exact character, and the service's 422 field
// paths ("scene.objects[3].radius", the server's field_path format) at their key.
//
// parse(text) -> { value, spans } where spans maps a path to { start, end, keyStart }
// (character offsets; keyStart is where the "key" of an object member begins, else start).
// On a syntax error it throws JsonSyntaxError with .pos, .line and .column (1-based).

export class JsonSyntaxError extends Error {
  constructor(message, text, pos) {
    const { line, column } = lineColumn(text, pos);
    super(`${message} (line ${line}, column ${column})`);
    this.name = 'JsonSyntaxError';
    this.reason = message;
    this.pos = pos;
    this.line = line;
    this.column = column;
  }
}

export function lineColumn(text, pos) {
  let line = 1;
  let last = -1;
  for (let i = 0; i < pos && i < text.length; i++) {
    if (text.charCodeAt(i) === 10) {
      line++;
      last = i;
    }
  }
  return { line, column: pos - last };
}

export function childPath(parent, key) {
  if (typeof key === 'number') return `${parent === 'body' ? '' : parent}[${key}]`;
  return parent === 'body' ? key : `${parent}.${key}`;
}

const describe = (ch) => (ch === undefined ? 'end of input' : `'${ch}'`);

export function parse(text) {
  let i = 0;
  const spans = new Map();
  const fail = (msg, at = i) => {
    throw new JsonSyntaxError(msg, text, at);
  };
  const ws = () => {
    while (i < text.length) {
      const c = text[i];
      if (c === ' ' || c === '\n' || c === '\r' || c === '\t') i++;
      else break;
    }
  };
  const string = () => {
    const start = i;
    i++; // opening quote
    let out = '';
    for (;;) {
      if (i >= text.length) fail('unterminated string', start);
      const c = text[i];
      if (c === '"') {
        i++;
        return out;
      }
      if (c === '\\') {
        const e = text[i + 1];
        const map = { '"': '"', '\\': '\\', '/': '/', b: '\b', f: '\f', n: '\n', r: '\r', t: '\t' };
        if (e in map) {
          out += map[e];
          i += 2;
        } else if (e === 'u' && /^[0-9a-fA-F]{4}$/.test(text.slice(i + 2, i + 6))) {
          out += String.fromCharCode(parseInt(text.slice(i + 2, i + 6), 16));
          i += 6;
        } else fail('invalid escape in string');
      } else if (c.charCodeAt(0) < 0x20) {
        fail('control character in string (use \\n)');
      } else {
        out += c;
        i++;
      }
    }
  };
  const number = () => {
    const m = /^-?(0|[1-9]\d*)(\.\d+)?([eE][+-]?\d+)?/.exec(text.slice(i, i + 400));
    if (!m) fail(`unexpected ${describe(text[i])}`);
    i += m[0].length;
    return Number(m[0]);
  };
  const literal = (word, value) => {
    if (text.startsWith(word, i)) {
      i += word.length;
      return value;
    }
    return fail(`unexpected ${describe(text[i])}`);
  };
  const value = (path, keyStart) => {
    ws();
    const start = i;
    const c = text[i];
    let v;
    if (c === '{') {
      i++;
      v = {};
      ws();
      if (text[i] === '}') i++;
      else {
        for (;;) {
          ws();
          if (text[i] !== '"') fail(`expected a "quoted" key, found ${describe(text[i])}`);
          const kStart = i;
          const key = string();
          if (Object.hasOwn(v, key)) fail(`duplicate key "${key}"`, kStart);
          ws();
          if (text[i] !== ':') fail(`expected ':' after key "${key}", found ${describe(text[i])}`);
          i++;
          const member = value(childPath(path, key), kStart);
          // defineProperty, not assignment: a "__proto__" key stays an ordinary member.
          Object.defineProperty(v, key, {
            value: member,
            enumerable: true,
            writable: true,
            configurable: true,
          });
          ws();
          if (text[i] === ',') {
            i++;
            ws();
            if (text[i] === '}') fail("trailing comma before '}'");
            continue;
          }
          if (text[i] === '}') {
            i++;
            break;
          }
          fail(`expected ',' or '}' after the value of "${key}", found ${describe(text[i])}`);
        }
      }
    } else if (c === '[') {
      i++;
      v = [];
      ws();
      if (text[i] === ']') i++;
      else {
        for (;;) {
          v.push(value(childPath(path, v.length)));
          ws();
          if (text[i] === ',') {
            i++;
            ws();
            if (text[i] === ']') fail("trailing comma before ']'");
            continue;
          }
          if (text[i] === ']') {
            i++;
            break;
          }
          fail(`expected ',' or ']' in a list, found ${describe(text[i])}`);
        }
      }
    } else if (c === '"') v = string();
    else if (c === 't') v = literal('true', true);
    else if (c === 'f') v = literal('false', false);
    else if (c === 'n') v = literal('null', null);
    else if (c === '-' || (c >= '0' && c <= '9')) v = number();
    else fail(`unexpected ${describe(c)}`);
    spans.set(path, { start, end: i, keyStart: keyStart ?? start });
    return v;
  };
  const v = value('body');
  ws();
  if (i < text.length) fail(`unexpected ${describe(text[i])} after the end of the JSON value`);
  return { value: v, spans };
}

// The span of `path`, or of its nearest ancestor that is in the text (a missing field is
// reported by the server at a path that does not exist yet: "scene.objects[0].center").
export function locate(spans, path) {
  let p = path;
  for (;;) {
    if (spans.has(p)) return { path: p, span: spans.get(p), exact: p === path };
    const cut = Math.max(p.lastIndexOf('.'), p.lastIndexOf('['));
    if (cut <= 0) return { path: 'body', span: spans.get('body'), exact: path === 'body' };
    p = p.slice(0, cut);
  }
}

// Pretty JSON with short lists of numbers on one line ([0, 1.5, 0]), the way people write
// vectors and colours, and two-space indentation elsewhere.
export function stringify(value, indent = '') {
  const next = `${indent}  `;
  if (Array.isArray(value)) {
    if (value.length === 0) return '[]';
    if (value.length <= 4 && value.every((x) => x === null || typeof x !== 'object')) {
      return `[${value.map((x) => JSON.stringify(x)).join(', ')}]`;
    }
    return `[\n${value.map((x) => next + stringify(x, next)).join(',\n')}\n${indent}]`;
  }
  if (value && typeof value === 'object') {
    const keys = Object.keys(value);
    if (keys.length === 0) return '{}';
    const body = keys.map((k) => `${next}${JSON.stringify(k)}: ${stringify(value[k], next)}`);
    return `{\n${body.join(',\n')}\n${indent}}`;
  }
  return JSON.stringify(value);
}
