#!/usr/bin/env bash
# The Khronos glTF-Validator (npm library, pinned) for tests/node/validate.js,
# installed into tests/node/node_modules (git-ignored) when missing.
set -euo pipefail
cd "$(dirname "$0")/../../tests/node"
VERSION=2.0.0-dev.3.10
if [ -f node_modules/gltf-validator/package.json ] &&
   grep -q "\"version\": \"$VERSION\"" node_modules/gltf-validator/package.json; then
  exit 0
fi
if ! command -v npm >/dev/null 2>&1; then
  echo "npm is missing: install Node.js (e.g. apt-get install -y nodejs npm) to validate glTF exports" >&2
  exit 1
fi
echo "installing gltf-validator@$VERSION into tests/node/node_modules"
npm install --no-save --no-audit --no-fund --prefix . "gltf-validator@$VERSION"
