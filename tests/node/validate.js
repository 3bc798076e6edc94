// Validates one .gltf or .glb with the Khronos glTF-Validator, external
// resources (the .bin) included. Prints the issues as JSON; exit 0 when
// there are no errors, 1 with errors, 2 when the file is not glTF at all.
// Usage: node tests/node/validate.js FILE
'use strict';
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

const file = process.argv[2];
if (!file) {
  console.error('usage: node validate.js FILE.gltf|FILE.glb');
  process.exit(2);
}
const dir = path.dirname(file);
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      fs.promises.readFile(path.resolve(dir, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  })
  .then(
    (report) => {
      console.log(JSON.stringify(report.issues));
      process.exit(report.issues.numErrors ? 1 : 0);
    },
    (error) => {
      console.error(String(error));
      process.exit(2);
    },
  );
