// The Khronos glTF-Validator (npm gltf-validator) on one GLB, for the tests: prints its
// report's issue counts and messages as JSON, so test assets are checked by the reference
// validator, not by our own importer.
//
// Usage: node tests/js/gltf_validate.mjs FILE.glb (or validate(bytes) from serve.mjs)
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import validator from 'gltf-validator';

export async function validate(bytes) {
  const report = await validator.validateBytes(bytes, {
    externalResourceFunction: () => Promise.reject(new Error('no external resources')),
  });
  const messages = report.issues.messages.map((m) => ({
    code: m.code, message: m.message, severity: m.severity, pointer: m.pointer,
  }));
  return { errors: report.issues.numErrors, warnings: report.issues.numWarnings, messages };
}

if (import.meta.url === pathToFileURL(process.argv[1]).href) {
  const file = process.argv[2];
  if (!file) {
    console.error('usage: node gltf_validate.mjs FILE.glb');
    process.exit(2);
  }
  console.log(JSON.stringify(await validate(new Uint8Array(readFileSync(file)))));
}
