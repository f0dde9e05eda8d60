// The Khronos glTF-Validator (npm gltf-validator) on one GLB, for the tests: prints its
// report's issue counts and messages as JSON, so test assets are checked by the reference
// validator, not by our own importer.
//
// Usage: node tests/js/gltf_validate.mjs FILE.glb
import { readFileSync } from 'node:fs';
import validator from 'gltf-validator';

const file = process.argv[2];
if (!file) {
  console.error('usage: node gltf_validate.mjs FILE.glb');
  process.exit(2);
}
const report = await validator.validateBytes(new Uint8Array(readFileSync(file)), {
  externalResourceFunction: () => Promise.reject(new Error('no external resources')),
});
const messages = report.issues.messages.map((m) => ({
  code: m.code, message: m.message, severity: m.severity, pointer: m.pointer,
}));
console.log(JSON.stringify({
  errors: report.issues.numErrors, warnings: report.issues.numWarnings, messages,
}));
