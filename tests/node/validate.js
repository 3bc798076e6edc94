// Validates .gltf / .glb files with the Khronos glTF-Validator, external
// resources (the .bin) included. Prints one JSON line per file,
// {"file": ..., "issues": {numErrors, numWarnings, ..., messages}}; exit 0
// when no file has errors, 1 when some file has, 2 when a file is not glTF
// at all (or cannot be read).
// Usage: node tests/node/validate.js FILE...
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function validate(file) {
  const dir = path.dirname(file);
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      fs.promises.readFile(path.resolve(dir, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  return report.issues;
}

(async () => {
  const files = process.argv.slice(2);
  if (files.length === 0) {
    console.error('usage: node validate.js FILE.gltf|FILE.glb...');
    process.exit(2);
  }
  let status = 0;
  for (const file of files) {
    try {
      const issues = await validate(file);
      console.log(JSON.stringify({ file, issues }));
      if (issues.numErrors) status = Math.max(status, 1);
    } catch (error) {
      console.error(`${file}: ${error}`);
      status = 2;
    }
  }
  process.exit(status);
})();
