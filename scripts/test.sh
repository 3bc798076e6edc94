#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: installs what the tests
# need (POV-Ray, the Khronos glTF-Validator; see scripts/setup.d/), then the
# whole cargo test suite, formatting and clippy.
set -euo pipefail
cd "$(dirname "$0")/.."

for setup in scripts/setup.d/*.sh; do
  [ -e "$setup" ] || continue
  echo "== setup: $setup"
  bash "$setup"
done

# Real public meshes for the importer tests live beside the checkout.
if [ -z "${SCENETOOL_ASSETS:-}" ] && [ -d ../shared/assets ]; then
  export SCENETOOL_ASSETS="$(cd ../shared/assets && pwd)"
fi

echo "== cargo fmt --check"
cargo fmt --check
echo "== cargo clippy"
cargo clippy --all-targets --quiet -- -D warnings
echo "== cargo test"
cargo test --all-targets --no-fail-fast "$@"
