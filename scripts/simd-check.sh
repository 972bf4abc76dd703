#!/usr/bin/env bash
# The wider reconstruction paths against the baseline SSE2 one: AVX2 (a
# build for x86-64-v3, as a rig built with `-C target-cpu=native` gets) and
# AVX-512 (x86-64-v4). For each level the CPU has: the core's unit tests
# (SIMD = scalar on every span and K) and clippy in that build, then the
# last frame's hash of a few bench scenes from it and from the baseline
# build, which must be the same bytes. A level the CPU lacks is skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
levels=()
grep -qw avx2 /proc/cpuinfo 2>/dev/null && levels+=(x86-64-v3)
grep -qw avx512bw /proc/cpuinfo 2>/dev/null && grep -qw avx512vl /proc/cpuinfo && levels+=(x86-64-v4)
if [ ${#levels[@]} -eq 0 ]; then
    echo "simd-check: no AVX2 on this CPU; skipped"
    exit 0
fi
cargo build --quiet --release -p lanesprite-testkit --example frame_cost
for cpu in "${levels[@]}"; do
    RUSTFLAGS="-C target-cpu=$cpu" CARGO_TARGET_DIR=target/$cpu cargo clippy --quiet -p lanesprite-core --all-targets -- -D warnings
    RUSTFLAGS="-C target-cpu=$cpu" CARGO_TARGET_DIR=target/$cpu cargo test --quiet --release -p lanesprite-core --lib
    RUSTFLAGS="-C target-cpu=$cpu" CARGO_TARGET_DIR=target/$cpu cargo build --quiet --release -p lanesprite-testkit --example frame_cost
done
packs=$(mktemp -d)
trap 'rm -rf "$packs"' EXIT
fail=0
while read -r scene veh k prec rs pyr extra; do
    pack=$packs/$scene-$prec-$pyr.lspk
    [ -f "$pack" ] || target/release/examples/frame_cost --scene "$scene" --precision "$prec" --pyramid "$pyr" --pack "$pack" --frames 0 >/dev/null
    args=(--scene "$scene" --vehicles "$veh" --levels "$k" --precision "$prec" --resample "$rs" --frames 3 --pack "$pack")
    # shellcheck disable=SC2086
    a=$(target/release/examples/frame_cost "${args[@]}" $extra 2>/dev/null | sed -E 's/.*hash ([0-9a-f]+).*/\1/')
    for cpu in "${levels[@]}"; do
        # shellcheck disable=SC2086
        b=$(target/$cpu/release/examples/frame_cost "${args[@]}" $extra 2>/dev/null | sed -E 's/.*hash ([0-9a-f]+).*/\1/')
        if [ "$a" = "$b" ]; then
            echo "simd-check: $scene $veh K$k $prec $rs pyramid $pyr $extra: $a from SSE2 and $cpu"
        else
            echo "simd-check: $scene $veh K$k $prec $rs pyramid $pyr $extra: SSE2 $a, $cpu $b" >&2
            fail=1
        fi
    done
done <<'POINTS'
pal 50 20 i16 bilinear 0
pal 50 20 i16 bicubic 0
pal 50 64 i16 nearest 0
pal 50 20 i16 bilinear 3 --lod 1.25
pal 50 20 i16 bilinear 0 --cull 0
qvga 10 5 i16 bilinear 0
qvga 10 20 i8 bilinear 0
POINTS
exit $fail
