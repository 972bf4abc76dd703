#!/usr/bin/env bash
# Instructions per frame of the renderer at a few benchmark points, counted
# by valgrind's callgrind inside `render_frames` of examples/frame_cost.rs
# (pack building and setup excluded), and the frame rate they imply on a
# 480 MHz Cortex-M7 at an assumed 1 instruction per cycle.
#
#   scripts/callgrind.sh            # the standard points
#   scripts/callgrind.sh qvga 10 5 i16 bicubic 0   # one point:
#        scene vehicles K precision resample band-rows(0 = whole frame) [still]
#   (a 7th argument `still` holds every vehicle still at its frame-0 place
#   and renders through a filled still cache: examples/frame_cost.rs --still)
#
#   PYRAMID=3 scripts/callgrind.sh pal 50 20 i16 bilinear 0
#        the same with a 3-level mip pyramid in the bench pack (default 0)
#   LOD=1.25 MARGIN_Q4=16 ...   level of detail in grey levels (default off),
#        pyramid margin in 1/16 (default the renderer's 1.5)
#
#   CULL=0 ...   without hidden-surface removal (default on)
#
#   CPU=x86-64-v3 scripts/callgrind.sh ...   the same built for that CPU level
#        (AVX2 reconstruction; target/x86-64-v3). Not `native`: valgrind
#        3.19 does not run AVX-512.
#
# Caveat: these are x86-64 instructions (the SSE2 baseline unless CPU=); a
# Thumb-2 build differs in count. The MCU figure is an estimate, not a
# measurement.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${FRAMES:-4}
if [ -n "${CPU:-}" ]; then
  RUSTFLAGS="-C target-cpu=$CPU" CARGO_TARGET_DIR=target/$CPU cargo build --quiet --release -p lanesprite-testkit --example frame_cost
  bin=target/$CPU/release/examples/frame_cost
else
  cargo build --quiet --release -p lanesprite-testkit --example frame_cost
  bin=target/release/examples/frame_cost
fi
mkdir -p target/bench-packs
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

point() {
  local scene=$1 veh=$2 k=$3 prec=$4 rs=$5 band=$6 motion=${7:-moving}
  local still=0
  [ "$motion" = still ] && still=1
  local pyr=${PYRAMID:-0}
  local pack=target/bench-packs/$scene-$prec.lspk
  [ "$pyr" != 0 ] && pack=target/bench-packs/$scene-$prec-pyramid$pyr.lspk
  # Build the pack cache outside valgrind.
  [ -f "$pack" ] || "$bin" --scene "$scene" --precision "$prec" --pyramid "$pyr" --pack "$pack" --frames 0 >/dev/null
  valgrind --tool=callgrind --callgrind-out-file="$out/cg" --toggle-collect='*render_frames*' \
    "$bin" --scene "$scene" --vehicles "$veh" --levels "$k" --precision "$prec" \
    --resample "$rs" --band "$band" --still "$still" --frames "$FRAMES" --pack "$pack" \
    ${LOD:+--lod "$LOD"} ${MARGIN_Q4:+--pyramid-margin-q4 "$MARGIN_Q4"} ${CULL:+--cull "$CULL"} >"$out/stdout" 2>"$out/stderr"
  local ir
  ir=$(grep -E '^summary:|^totals:' "$out/cg" | head -1 | awk '{print $2}')
  local hash
  hash=$(sed -E 's/.*hash ([0-9a-f]+).*/\1/' "$out/stdout")
  awk -v s="$scene" -v m="$motion" -v v="$veh" -v k="$k" -v p="$prec" -v r="$rs" -v b="$band" -v ir="$ir" -v n="$FRAMES" -v h="$hash" \
    'BEGIN { f = ir / n; printf "%-5s %-6s %4d %3d %-4s %-8s %4s %14.0f %9.1f %s\n", s, m, v, k, p, r, (b == 0 ? "frame" : b), f, 480e6 / f, h }'
}

printf "%-5s %-6s %4s %3s %-4s %-8s %4s %14s %9s %s\n" scene motion veh K prec resample band "instr/frame" "M7-fps" "hash(last frame)"
if [ $# -ge 6 ]; then
  point "$@"
  exit 0
fi
point qvga 10 5 i16 nearest 0
point qvga 10 5 i16 bilinear 0
point qvga 10 5 i16 bicubic 0
point qvga 10 5 i8 bilinear 0
point qvga 10 20 i16 bilinear 0
point qvga 10 0 i16 bilinear 0
point pal 10 5 i16 bilinear 0
point pal 50 20 i16 bilinear 0
point pal 50 20 i16 bilinear 16
point pal 50 20 i16 bicubic 0
point pal 100 20 i16 bilinear 0
point pal 50 20 i16 bilinear 0 still
point pal 50 20 i16 bilinear 16 still
