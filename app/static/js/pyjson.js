// JSON read and written exactly as Python's json.loads / json.dumps(separators=(',', ':'),
// ensure_ascii=False) do, so that a .gltf packed here has the same bytes, and so the same
// scene id, as one packed by the CLI (renderer/scenefile.py). JSON.parse/stringify cannot:
// they lose whether a number was written as an int or a float ("1.0" comes back as "1"),
// format exponents differently, round big ints and move integer-like keys first. Hand-written
// because no library reproduces Python's output; the grammar is JSON's plus Python's
// NaN/Infinity literals.
//
// Values: objects are { members: [[key, value], ...] } (file order, a repeated key keeps its
// first place and its last value, as in a Python dict), arrays are JS arrays, strings and
// booleans and null are themselves, numbers are { num: text } with their canonical text.

export class PyJsonError extends Error {}

const WS = /[ \t\n\r]*/y;
const NUMBER = /-?(?:0|[1-9]\d*)(\.\d+)?([eE][+-]?\d+)?/y;

// Python's repr(float): shortest round-trip digits (as JavaScript's), fixed notation for
// decimal exponents -5 < e < 16 with ".0" on integral values, else d.ddde+XX.
export function pyFloat(x) {
  if (Number.isNaN(x)) return 'NaN';
  if (!Number.isFinite(x)) return x > 0 ? 'Infinity' : '-Infinity';
  if (x === 0) return Object.is(x, -0) ? '-0.0' : '0.0';
  const sign = x < 0 ? '-' : '';
  const [mantissa, exp] = Math.abs(x).toExponential().split('e');
  const digits = mantissa.replace('.', '');
  const e = Number(exp);
  if (e < -4 || e >= 16) {
    const m = digits.length > 1 ? `${digits[0]}.${digits.slice(1)}` : digits;
    const ee = String(Math.abs(e)).padStart(2, '0');
    return `${sign}${m}e${e < 0 ? '-' : '+'}${ee}`;
  }
  const point = e + 1; // digits before the decimal point
  if (point <= 0) return `${sign}0.${'0'.repeat(-point)}${digits}`;
  if (point >= digits.length) return `${sign}${digits}${'0'.repeat(point - digits.length)}.0`;
  return `${sign}${digits.slice(0, point)}.${digits.slice(point)}`;
}

export function parse(text) {
  let i = 0;
  const fail = (what) => {
    throw new PyJsonError(`${what} at character ${i}`);
  };
  const ws = () => {
    WS.lastIndex = i;
    WS.exec(text);
    i = WS.lastIndex;
  };
  const string = () => {
    // The closing quote is the first one not escaped; JSON.parse decodes (and checks) it.
    let j = i + 1;
    for (;;) {
      j = text.indexOf('"', j);
      if (j < 0) fail('unterminated string');
      let k = j - 1;
      while (text.charCodeAt(k) === 92) k--;
      if ((j - k) % 2 === 1) break; // an even number of backslashes before it
      j++;
    }
    let s;
    try {
      s = JSON.parse(text.slice(i, j + 1));
    } catch {
      fail('bad string');
    }
    i = j + 1;
    return s;
  };
  const value = (depth) => {
    if (depth > 1000) fail('too deeply nested'); // Python's recursion limit, roughly
    ws();
    const c = text[i];
    if (c === '{') {
      i++;
      const members = [];
      const at = new Map();
      ws();
      if (text[i] === '}') {
        i++;
        return { members };
      }
      for (;;) {
        ws();
        if (text[i] !== '"') fail('expected a key');
        const key = string();
        ws();
        if (text[i++] !== ':') fail("expected ':'");
        const v = value(depth + 1);
        if (at.has(key)) members[at.get(key)][1] = v;
        else {
          at.set(key, members.length);
          members.push([key, v]);
        }
        ws();
        const d = text[i++];
        if (d === '}') return { members };
        if (d !== ',') fail("expected ',' or '}'");
      }
    }
    if (c === '[') {
      i++;
      const items = [];
      ws();
      if (text[i] === ']') {
        i++;
        return items;
      }
      for (;;) {
        items.push(value(depth + 1));
        ws();
        const d = text[i++];
        if (d === ']') return items;
        if (d !== ',') fail("expected ',' or ']'");
      }
    }
    if (c === '"') return string();
    for (const [word, v] of [['true', true], ['false', false], ['null', null]]) {
      if (text.startsWith(word, i)) {
        i += word.length;
        return v;
      }
    }
    for (const word of ['NaN', 'Infinity', '-Infinity']) {
      if (text.startsWith(word, i)) {
        i += word.length;
        return { num: word };
      }
    }
    NUMBER.lastIndex = i;
    const m = NUMBER.exec(text);
    if (!m) fail('unexpected character');
    i = NUMBER.lastIndex;
    // Python: an int unless there is a fraction or an exponent.
    return { num: m[1] || m[2] ? pyFloat(Number(m[0])) : BigInt(m[0]).toString() };
  };
  const out = value(0);
  ws();
  if (i !== text.length) fail('extra data');
  return out;
}

export function dumps(v) {
  if (v === null) return 'null';
  if (v === true) return 'true';
  if (v === false) return 'false';
  if (typeof v === 'string') return JSON.stringify(v); // the same escapes as Python's
  if (Array.isArray(v)) return `[${v.map(dumps).join(',')}]`;
  if ('num' in v) return v.num;
  return `{${v.members.map(([k, x]) => `${JSON.stringify(k)}:${dumps(x)}`).join(',')}}`;
}

// Helpers for the packer: an object's member, and setting one in place.
export const isObj = (v) => v !== null && typeof v === 'object' && Array.isArray(v.members);
export const get = (obj, key) => obj.members.find(([k]) => k === key)?.[1];
export function set(obj, key, value) {
  const m = obj.members.find(([k]) => k === key);
  if (m) m[1] = value;
  else obj.members.push([key, value]);
}
