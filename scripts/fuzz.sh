#!/usr/bin/env bash
# Fuzzing campaign: every cargo-fuzz target, seeded with every fixture (and
# the shared real meshes when present), for SECONDS each (default 60).
#   bash scripts/fuzz.sh            # 60 s per target
#   bash scripts/fuzz.sh 1800       # the 30-minute campaign of docs/robustness.md
#   bash scripts/fuzz.sh 60 parse   # one target
# Needs cargo-fuzz (`cargo install cargo-fuzz`); the toolchain here is
# stable, so RUSTC_BOOTSTRAP=1 enables the sanitizer flags cargo-fuzz passes.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(parse fmt_roundtrip obj_import gltf_import)
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked
assets="${SCENETOOL_ASSETS:-../shared/assets}"

seed() {
  local target=$1 dir=fuzz/corpus/$1
  mkdir -p "$dir"
  case "$target" in
    parse|fmt_roundtrip) find fixtures -name '*.scene' -exec cp {} "$dir"/ \; ;;
    obj_import) find fixtures "$assets" -name '*.obj' -size -256k -exec cp {} "$dir"/ \; 2>/dev/null || true ;;
    gltf_import) find fixtures "$assets" \( -name '*.gltf' -o -name '*.glb' \) -size -256k -exec cp {} "$dir"/ \; 2>/dev/null || true ;;
  esac
}

for target in "${targets[@]}"; do
  seed "$target"
  echo "== fuzz $target for ${seconds}s"
  RUSTC_BOOTSTRAP=1 cargo fuzz run --fuzz-dir fuzz "$target" "fuzz/corpus/$target" -- \
    -max_total_time="$seconds" -rss_limit_mb=4096 -max_len=65536 -timeout=10 -print_final_stats=1
done
