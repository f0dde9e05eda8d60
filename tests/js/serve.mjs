// The tests' Node readers in one long-lived process (tests/readers.py starts one per pytest
// process): a node start costs more than most reads. One request a line on stdin,
// {"tool": "ktx_dump" | "gltf_validate", "file": PATH}; one answer a line on stdout,
// {"result": ...} or {"error": MESSAGE}, in order.
import { readFileSync } from 'node:fs';
import { createInterface } from 'node:readline';
import { dump } from './ktx_dump.mjs';
import { validate } from './gltf_validate.mjs';

const tools = { ktx_dump: dump, gltf_validate: validate };

for await (const line of createInterface({ input: process.stdin })) {
  let answer;
  try {
    const { tool, file } = JSON.parse(line);
    answer = { result: await tools[tool](new Uint8Array(readFileSync(file))) };
  } catch (err) {
    answer = { error: String(err && err.stack ? err.stack : err) };
  }
  process.stdout.write(JSON.stringify(answer) + '\n');
}
