#!/usr/bin/env bash
# Peer comparison: ffmpeg's `overlay` filter compositing 50 sprites
# (yuva420p, with a car-shaped alpha) onto a 720x576 4:2:0 frame, one
# thread, against lanesprite rendering 50 moving vehicles (K = 20, bilinear,
# i16 basis, 720x576 4:2:0, whole frames, one thread) on the benchmark scene.
#
# ffmpeg is measured twice:
#  - moving (the ratio on the last line): one sprite per vehicle that
#    lanesprite draws at output frame 0, an animated 8-frame clip looped from
#    memory (`loop=loop=-1:size=8`), scaled every frame to the vehicle's
#    window and overlaid at its position. Size and position go linearly from
#    the window at frame 0 to the one at frame 59 (`x y w h x y w h` lines
#    written by examples/frame_cost.rs --motion; the bench trajectories are
#    close to linear over 60 frames) and repeat every 60 frames;
#  - static: the same sprites made once at their frame-0 window size and
#    position (`--windows`), one frame looped, so ffmpeg only composites.
#
# lanesprite is measured end to end through `lanesprite render` (Y4M to
# stdout, into /dev/null) on the benchmark pack and a scenario of the same
# 50 instances, both written by examples/frame_cost.rs; its own summary
# line gives the frames/s.
#
# lanesprite is also timed on the same 50 vehicles standing still (speed 0,
# served by the still cache), printed before the last line.
# The four measurements are run ROUNDS times, interleaved; the median
# frames/s of each is printed, and the last line is `ratio R` = lanesprite
# fps / ffmpeg fps, moving against moving.
# DUMP=FILE.png also writes the first moving ffmpeg frame, for a look.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
FF_FRAMES=${FF_FRAMES:-250}
LS_FRAMES=${LS_FRAMES:-60}
command -v ffmpeg >/dev/null || { echo "ffmpeg not installed" >&2; exit 2; }
cargo build --quiet --release -p lanesprite-testkit --example frame_cost -p lanesprite --bin lanesprite
bin=target/release/examples/frame_cost
# CPU=x86-64-v3 times a lanesprite built for that CPU level (AVX2).
lsbin=target/release/lanesprite
if [ -n "${CPU:-}" ]; then
  RUSTFLAGS="-C target-cpu=$CPU" CARGO_TARGET_DIR=target/$CPU cargo build --quiet --release -p lanesprite --bin lanesprite
  lsbin=target/$CPU/release/lanesprite
fi
mkdir -p target/bench-packs
pack=target/bench-packs/pal-i16.lspk
scen=target/bench-packs/pal-50.toml
wins=target/bench-packs/pal-50-windows.txt
motion=target/bench-packs/pal-50-motion.txt
"$bin" --scene pal --vehicles 50 --precision i16 --pack "$pack" --scenario "$scen" \
  --windows "$wins" --motion "$motion" --frames 0 >/dev/null
[ -s "$wins" ] || { echo "no windows drawn at frame 0" >&2; exit 1; }
# The same 50 vehicles standing still (speed 0): a queue, where the still
# cache composites them from memory. Printed for information; the ratio on
# the last line is for the moving ones.
still=target/bench-packs/pal-50-still.toml
sed -E 's/^speed = .*/speed = 0/' "$scen" >"$still"
# The same pack with a 3-level mip pyramid, drawn with level of detail:
# the fast setting (LOD 1.25 grey levels, pyramid margin 1.25).
pyr_pack=target/bench-packs/pal-i16-pyramid3.lspk
[ -f "$pyr_pack" ] || "$bin" --scene pal --precision i16 --pyramid 3 --pack "$pyr_pack" --frames 0 >/dev/null
fast=(--lod 1.25 --pyramid-margin 1.25)

# The sprite source: an 8-frame clip with a car-shaped alpha mask.
sprite="testsrc2=s=160x96:r=25,trim=end_frame=8,format=yuva420p,geq=lum='lum(X,Y)':cb='cb(X,Y)':cr='cr(X,Y)':a='if(lt(abs(X-80)*0.55+abs(Y-48),46),255,0)'"

# graph WINDOWS_FILE: split the source into one branch per line, scale each
# branch once to its w x h, loop that frame forever, overlay it at x,y.
graph() {
  local n i=0 g="" prev="0:v" x y w h out
  n=$(wc -l <"$1")
  g="[1:v]split=$n"
  for i in $(seq 0 $((n - 1))); do g+="[p$i]"; done
  g+=";"
  i=0
  while read -r x y w h; do
    g+="[p$i]trim=end_frame=1,scale=$w:$h,loop=loop=-1:size=1[s$i];"
    i=$((i + 1))
  done <"$1"
  i=0
  while read -r x y w h; do
    out="t$i"; [ "$i" -eq $((n - 1)) ] && out="out"
    g+="[$prev][s$i]overlay=x=$x:y=$y:format=yuv420[$out];"
    prev=$out
    i=$((i + 1))
  done <"$1"
  echo "${g%;}"
}
# graph_moving MOTION_FILE: per line one branch of the clip, looped from
# memory, scaled every frame to w(n) x h(n) and overlaid at x(n), y(n), each
# linear from the frame-0 to the frame-59 window, n taken modulo 60.
graph_moving() {
  local n i=0 g="" prev="0:v" x y w h x1 y1 w1 h1 out m="mod(n\,60)/59"
  n=$(wc -l <"$1")
  g="[1:v]split=$n"
  for i in $(seq 0 $((n - 1))); do g+="[p$i]"; done
  g+=";"
  i=0
  while read -r x y w h x1 y1 w1 h1; do
    g+="[p$i]loop=loop=-1:size=8,scale=w='$w+($w1-$w)*$m':h='$h+($h1-$h)*$m':eval=frame[s$i];"
    i=$((i + 1))
  done <"$1"
  i=0
  while read -r x y w h x1 y1 w1 h1; do
    out="t$i"; [ "$i" -eq $((n - 1)) ] && out="out"
    g+="[$prev][s$i]overlay=x='$x+($x1-$x)*$m':y='$y+($y1-$y)*$m':eval=frame:format=yuv420[$out];"
    prev=$out
    i=$((i + 1))
  done <"$1"
  echo "${g%;}"
}
graph_same=$(graph "$wins")
graph_moving=$(graph_moving "$motion")

ff_run() { # GRAPH OUTPUT-ARGS...
  local g=$1; shift
  ffmpeg -hide_banner -nostats -benchmark -threads 1 -filter_threads 1 -filter_complex_threads 1 \
    -f lavfi -i "color=c=gray:s=720x576:r=25,format=yuv420p" -f lavfi -i "$sprite" \
    -filter_complex "$g" -map "[out]" "$@" 2>&1
}

ffmpeg_fps() { # GRAPH
  local log rt
  log=$(ff_run "$1" -frames:v "$FF_FRAMES" -f null -)
  rt=$(echo "$log" | sed -nE 's/.*rtime=([0-9.]+)s.*/\1/p' | tail -1)
  awk -v n="$FF_FRAMES" -v t="$rt" 'BEGIN { printf "%.2f\n", n / t }'
}

# ls_fps [SCENARIO [PACK [RENDER ARGS...]]]
ls_fps() {
  local sc=${1:-$scen} pk=${2:-$pack}
  shift $(($# < 2 ? $# : 2))
  "$lsbin" render --scene "$pk" --scenario "$sc" --levels 20 \
    --resample bilinear --frames "$LS_FRAMES" "$@" -o - 2>&1 >/dev/null \
    | sed -nE 's/.*\(([0-9.]+) fps.*/\1/p' | tail -1
}

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }

if [ -n "${DUMP:-}" ]; then
  ff_run "$graph_moving" -frames:v 1 -y "$DUMP" >/dev/null
fi

ff=(); ffm=(); ls=(); lss=(); lsf=()
for r in $(seq 1 "$ROUNDS"); do
  ls+=("$(ls_fps)")
  lss+=("$(ls_fps "$still")")
  lsf+=("$(ls_fps "$scen" "$pyr_pack" "${fast[@]}")")
  ffm+=("$(ffmpeg_fps "$graph_moving")")
  ff+=("$(ffmpeg_fps "$graph_same")")
  echo "round $r: lanesprite ${ls[-1]} fps (standing still ${lss[-1]}, LOD + pyramid ${lsf[-1]}), ffmpeg overlay moving ${ffm[-1]} fps, static ${ff[-1]} fps"
done
lsm=$(printf '%s\n' "${ls[@]}" | median)
lssm=$(printf '%s\n' "${lss[@]}" | median)
lsfm=$(printf '%s\n' "${lsf[@]}" | median)
ffsm=$(printf '%s\n' "${ff[@]}" | median)
ffmm=$(printf '%s\n' "${ffm[@]}" | median)
n=$(wc -l <"$motion")
echo "lanesprite (50 vehicles moving, K=20, bilinear, i16, 720x576 4:2:0, 1 thread): $lsm fps (median of $ROUNDS)"
echo "ffmpeg overlay static ($(wc -l <"$wins") sprites at lanesprite's frame-0 windows, 1 thread): $ffsm fps (median of $ROUNDS), ratio $(awk -v a="$lsm" -v b="$ffsm" 'BEGIN { printf "%.2f", a / b }')"
echo "ffmpeg overlay moving ($n animated 8-frame sprites, scaled and placed per frame along lanesprite's windows, 1 thread): $ffmm fps (median of $ROUNDS)"
awk -v a="$lssm" -v b="$ffmm" -v n="$ROUNDS" 'BEGIN { printf "lanesprite, the same 50 vehicles standing still (still cache): %s fps (median of %d), ratio %.2f to moving ffmpeg\n", a, n, a / b }'
awk -v a="$lsfm" -v b="$ffmm" -v n="$ROUNDS" -v f="${fast[*]}" 'BEGIN { printf "lanesprite moving, pyramid 3 pack, %s: %s fps (median of %d), ratio %.2f to moving ffmpeg\n", f, a, n, a / b }'
awk -v a="$lsm" -v b="$ffmm" 'BEGIN { printf "ratio %.2f\n", a / b }'
