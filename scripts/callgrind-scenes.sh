#!/bin/bash
# Instruction counts of whole renders, stable on a noisy machine (issue 7's
# before/after measure; docs/performance.md quotes it):
#
#   scripts/callgrind-scenes.sh BINARY...
#
# For each scene and each scenetool binary: `BINARY render SCENE` under
# valgrind --tool=callgrind at 40 x 30 on 1 thread (8 x 8 full
# anti-aliasing; depth of field 16 lens samples, soft shadows 16 shadow
# samples), then one line: scene, binary, instructions, and the first 8
# hex digits of the image's md5 (byte-identical images have equal ones).
# Give each binary a distinct file name: the images are written to
# $TMPDIR/callgrind-scenes-<binary name>-<scene>.pfm.
# SCENES="a.scene b.scene" picks other scenes. The default list includes
# the 10,000 spheres that `cargo bench --bench error` writes to
# target/tmp/error-bench/spheres-10k.scene (skipped while missing).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
default="$root/benches/scenes/whitted.scene $root/fixtures/showcase.scene
  $root/target/tmp/error-bench/spheres-10k.scene $root/benches/scenes/depth-of-field.scene
  $root/benches/scenes/soft-shadows.scene"
tmp=${TMPDIR:-/tmp}
[ $# -gt 0 ] || { echo "usage: $0 BINARY..." >&2; exit 2; }
for scene in ${SCENES:-$default}; do
  [ -f "$scene" ] || { echo "$(basename "$scene"): missing, skipped" >&2; continue; }
  for binary in "$@"; do
    extra="--aa-samples 8 --aa-mode full"
    case $scene in *depth*) extra="--lens-samples 16" ;; *soft*) extra="--shadow-samples 16" ;; esac
    image=$tmp/callgrind-scenes-$(basename "$binary")-$(basename "$scene").pfm
    log=$tmp/callgrind-scenes.$$.out
    # shellcheck disable=SC2086
    refs=$(valgrind --tool=callgrind --callgrind-out-file="$log" "$binary" render "$scene" -o "$image" \
      --width 40 --height 30 --threads 1 --quiet $extra 2>&1 | awk '/refs/ {print $NF}')
    rm -f "$log"
    echo "$(basename "$scene") $(basename "$binary") $refs $(md5sum < "$image" | cut -c1-8)"
  done
done
