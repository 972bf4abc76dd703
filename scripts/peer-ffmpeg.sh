#!/usr/bin/env bash
# Peer comparison: ffmpeg's `overlay` filter compositing 50 pre-rendered
# sprites (yuva420p, with a car-shaped alpha) onto a 720x576 4:2:0 frame, one
# thread, against lanesprite rendering 50 vehicles (K = 20, bilinear, i16
# basis, 720x576 4:2:0, whole frames, one thread) on the benchmark scene.
#
# ffmpeg is measured twice:
#  - same-size sprites: one sprite per window that lanesprite draws at output
#    frame 0 of the benchmark instances, with that window's size and
#    position (`x y w h` lines written by examples/frame_cost.rs --windows);
#  - the older fixed case: 50 sprites of 160x96 at spread-out positions.
# In both, every sprite is made once (a 1-frame testsrc2 picture, alpha by
# geq, `scale` to its size) and then repeated from memory by
# `loop=loop=-1:size=1`, so per output frame ffmpeg only composites.
#
# lanesprite is measured end to end through `lanesprite render` (Y4M to
# stdout, into /dev/null) on the benchmark pack and a scenario of the same
# 50 instances, both written by examples/frame_cost.rs; its own summary
# line gives the frames/s. (Its windows move over the LS_FRAMES frames; the
# same-size ffmpeg sprites stay at their frame-0 windows.)
#
# lanesprite is also timed on the same 50 vehicles standing still (speed 0,
# served by the still cache), printed before the last line.
# The four measurements are run ROUNDS times, interleaved; the median
# frames/s of each is printed, then the total sprite areas, and the last
# line is `ratio R` = lanesprite fps / ffmpeg fps for the same-size sprites.
# DUMP=FILE.png also writes the first same-size ffmpeg frame, for a look.
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${ROUNDS:-3}
FF_FRAMES=${FF_FRAMES:-250}
LS_FRAMES=${LS_FRAMES:-60}
command -v ffmpeg >/dev/null || { echo "ffmpeg not installed" >&2; exit 2; }
cargo build --quiet --release -p lanesprite-testkit --example frame_cost --bin lanesprite
bin=target/release/examples/frame_cost
mkdir -p target/bench-packs
pack=target/bench-packs/pal-i16.lspk
scen=target/bench-packs/pal-50.toml
wins=target/bench-packs/pal-50-windows.txt
"$bin" --scene pal --vehicles 50 --precision i16 --pack "$pack" --scenario "$scen" \
  --windows "$wins" --frames 0 >/dev/null
[ -s "$wins" ] || { echo "no windows drawn at frame 0" >&2; exit 1; }
# The same 50 vehicles standing still (speed 0): a queue, where the still
# cache composites them from memory. Printed for information; the ratio on
# the last line is for the moving ones.
still=target/bench-packs/pal-50-still.toml
sed -E 's/^speed = .*/speed = 0/' "$scen" >"$still"

fixed=target/bench-packs/fixed-160x96-windows.txt
for i in $(seq 0 49); do
  echo "$(( (i * 137) % 560 )) $(( (i * 89) % 480 )) 160 96"
done >"$fixed"

# The sprite source: one 160x96 frame with a car-shaped alpha mask.
sprite="testsrc2=s=160x96:r=25,trim=end_frame=1,format=yuva420p,geq=lum='lum(X,Y)':cb='cb(X,Y)':cr='cr(X,Y)':a='if(lt(abs(X-80)*0.55+abs(Y-48),46),255,0)'"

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
    g+="[p$i]scale=$w:$h,loop=loop=-1:size=1[s$i];"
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
graph_same=$(graph "$wins")
graph_fixed=$(graph "$fixed")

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

ls_fps() {
  target/release/lanesprite render --scene "$pack" --scenario "${1:-$scen}" --levels 20 \
    --resample bilinear --frames "$LS_FRAMES" -o - 2>&1 >/dev/null \
    | sed -nE 's/.*\(([0-9.]+) fps.*/\1/p' | tail -1
}

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }

if [ -n "${DUMP:-}" ]; then
  ff_run "$graph_same" -frames:v 1 -y "$DUMP" >/dev/null
fi

ff=(); ffx=(); ls=(); lss=()
for r in $(seq 1 "$ROUNDS"); do
  ls+=("$(ls_fps)")
  lss+=("$(ls_fps "$still")")
  ff+=("$(ffmpeg_fps "$graph_same")")
  ffx+=("$(ffmpeg_fps "$graph_fixed")")
  echo "round $r: lanesprite ${ls[-1]} fps (standing still ${lss[-1]}), ffmpeg overlay same-size ${ff[-1]} fps, 160x96 ${ffx[-1]} fps"
done
lsm=$(printf '%s\n' "${ls[@]}" | median)
lssm=$(printf '%s\n' "${lss[@]}" | median)
ffm=$(printf '%s\n' "${ff[@]}" | median)
ffxm=$(printf '%s\n' "${ffx[@]}" | median)
n=$(wc -l <"$wins")
echo "lanesprite (50 vehicles, K=20, bilinear, i16, 720x576 4:2:0, 1 thread): $lsm fps (median of $ROUNDS)"
echo "ffmpeg overlay ($n sprites of lanesprite's frame-0 window sizes, yuva420p onto 720x576, 1 thread): $ffm fps (median of $ROUNDS)"
echo "ffmpeg overlay (50 sprites 160x96 yuva420p onto 720x576, 1 thread): $ffxm fps (median of $ROUNDS)"
awk '{ a += $3 * $4; s = $3 "x" $4
       if (NR == 1 || $3 * $4 < amin) { amin = $3 * $4; smin = s }
       if (NR == 1 || $3 * $4 > amax) { amax = $3 * $4; smax = s } }
     END { printf "sprite area: same-size %d windows, %d px (smallest %s, largest %s); fixed 50 x 160x96 = %d px\n",
           NR, a, smin, smax, 50 * 160 * 96 }' "$wins"
awk -v a="$lssm" -v b="$ffm" -v n="$ROUNDS" 'BEGIN { printf "lanesprite, the same 50 vehicles standing still (still cache): %s fps (median of %d), ratio %.2f\n", a, n, a / b }'
awk -v a="$lsm" -v b="$ffm" 'BEGIN { printf "ratio %.2f\n", a / b }'
