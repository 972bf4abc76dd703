#!/usr/bin/env bash
# Peer comparison: ffmpeg's `overlay` filter compositing 50 pre-rendered
# sprites of 160x96 (with alpha) onto a 720x576 4:2:0 frame, one thread,
# against lanesprite rendering 50 vehicles (K = 20, bilinear, i16 basis,
# 720x576 4:2:0, whole frames, one thread) on the benchmark scene. Both are
# run ROUNDS times, interleaved; the median frames/s of each is printed and
# the last line is `ratio R` = lanesprite fps / ffmpeg fps.
#
# lanesprite is measured end to end through `lanesprite render` (Y4M to
# stdout, into /dev/null) on the benchmark pack and a scenario of the same
# 50 instances, both written by examples/frame_cost.rs; its own summary
# line gives the frames/s.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
FF_FRAMES=${FF_FRAMES:-250}
LS_FRAMES=${LS_FRAMES:-60}
command -v ffmpeg >/dev/null || { echo "ffmpeg not installed" >&2; exit 2; }
cargo build --quiet --release -p lanesprite --example frame_cost --bin lanesprite
bin=target/release/examples/frame_cost
mkdir -p target/bench-packs
pack=target/bench-packs/pal-i16.lspk
scen=target/bench-packs/pal-50.toml
"$bin" --scene pal --vehicles 50 --precision i16 --pack "$pack" --scenario "$scen" --frames 0 >/dev/null

# The sprite: a 160x96 picture with a car-shaped alpha mask, made once and
# looped from memory (the `loop` filter), so per frame ffmpeg only composites.
sprite="testsrc2=s=160x96:r=25:d=1,format=yuva420p,geq=lum='lum(X,Y)':cb='cb(X,Y)':cr='cr(X,Y)':a='if(lt(abs(X-80)*0.55+abs(Y-48),46),255,0)',loop=loop=-1:size=25"
graph="[1:v]split=50"
for i in $(seq 0 49); do graph+="[s$i]"; done
graph+=";"
prev="0:v"
for i in $(seq 0 49); do
  x=$(( (i * 137) % 560 )); y=$(( (i * 89) % 480 ))
  out="t$i"; [ "$i" -eq 49 ] && out="out"
  graph+="[$prev][s$i]overlay=x=$x:y=$y:format=yuv420[$out];"
  prev=$out
done
graph=${graph%;}

ffmpeg_fps() {
  local log
  log=$(ffmpeg -hide_banner -nostats -benchmark -threads 1 -filter_threads 1 -filter_complex_threads 1 \
    -f lavfi -i "color=c=gray:s=720x576:r=25,format=yuv420p" -f lavfi -i "$sprite" \
    -filter_complex "$graph" -map "[out]" -frames:v "$FF_FRAMES" -f null - 2>&1)
  local rt
  rt=$(echo "$log" | sed -nE 's/.*rtime=([0-9.]+)s.*/\1/p' | tail -1)
  awk -v n="$FF_FRAMES" -v t="$rt" 'BEGIN { printf "%.2f\n", n / t }'
}

ls_fps() {
  target/release/lanesprite render --scene "$pack" --scenario "$scen" --levels 20 \
    --resample bilinear --frames "$LS_FRAMES" -o - 2>&1 >/dev/null \
    | sed -nE 's/.*\(([0-9.]+) fps.*/\1/p' | tail -1
}

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }

ff=(); ls=()
for r in $(seq 1 "$ROUNDS"); do
  ls+=("$(ls_fps)")
  ff+=("$(ffmpeg_fps)")
  echo "round $r: lanesprite ${ls[-1]} fps, ffmpeg overlay ${ff[-1]} fps"
done
lsm=$(printf '%s\n' "${ls[@]}" | median)
ffm=$(printf '%s\n' "${ff[@]}" | median)
echo "lanesprite (50 vehicles, K=20, bilinear, i16, 720x576 4:2:0, 1 thread): $lsm fps (median of $ROUNDS)"
echo "ffmpeg overlay (50 sprites 160x96 yuva420p onto 720x576, 1 thread): $ffm fps (median of $ROUNDS)"
awk -v a="$lsm" -v b="$ffm" 'BEGIN { printf "ratio %.2f\n", a / b }'
