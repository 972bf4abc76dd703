#!/usr/bin/env bash
# The AVX2 reconstruction path (a build for x86-64-v3 or newer, as a rig
# built with `-C target-cpu=native` gets) against the baseline SSE2 one:
# the core's unit tests (SIMD = scalar on every span and K) in that build,
# then the last frame's hash of a few bench scenes from both builds, which
# must be the same bytes. Skipped where the CPU has no AVX2.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! grep -qw avx2 /proc/cpuinfo 2>/dev/null; then
    echo "simd-check: no AVX2 on this CPU; skipped"
    exit 0
fi
v3=target/x86-64-v3
RUSTFLAGS="-C target-cpu=x86-64-v3" CARGO_TARGET_DIR=$v3 cargo clippy --quiet -p lanesprite-core --all-targets -- -D warnings
RUSTFLAGS="-C target-cpu=x86-64-v3" CARGO_TARGET_DIR=$v3 cargo test --quiet --release -p lanesprite-core --lib
RUSTFLAGS="-C target-cpu=x86-64-v3" CARGO_TARGET_DIR=$v3 cargo build --quiet --release -p lanesprite-testkit --example frame_cost
cargo build --quiet --release -p lanesprite-testkit --example frame_cost
packs=$(mktemp -d)
trap 'rm -rf "$packs"' EXIT
fail=0
while read -r scene veh k prec rs pyr extra; do
    pack=$packs/$scene-$prec-$pyr.lspk
    [ -f "$pack" ] || target/release/examples/frame_cost --scene "$scene" --precision "$prec" --pyramid "$pyr" --pack "$pack" --frames 0 >/dev/null
    args=(--scene "$scene" --vehicles "$veh" --levels "$k" --precision "$prec" --resample "$rs" --frames 3 --pack "$pack")
    # shellcheck disable=SC2086
    a=$(target/release/examples/frame_cost "${args[@]}" $extra 2>/dev/null | sed -E 's/.*hash ([0-9a-f]+).*/\1/')
    # shellcheck disable=SC2086
    b=$($v3/release/examples/frame_cost "${args[@]}" $extra 2>/dev/null | sed -E 's/.*hash ([0-9a-f]+).*/\1/')
    if [ "$a" = "$b" ]; then
        echo "simd-check: $scene $veh K$k $prec $rs pyramid $pyr $extra: $a in both"
    else
        echo "simd-check: $scene $veh K$k $prec $rs pyramid $pyr $extra: SSE2 $a, AVX2 $b" >&2
        fail=1
    fi
done <<'POINTS'
pal 50 20 i16 bilinear 0
pal 50 20 i16 bicubic 0
pal 50 64 i16 nearest 0
pal 50 20 i16 bilinear 3 --lod 1.25
qvga 10 5 i16 bilinear 0
qvga 10 20 i8 bilinear 0
POINTS
exit $fail
