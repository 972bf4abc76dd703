#!/usr/bin/env bash
# The automatic keys against the hand keys of fixtures/annotations/, per clip:
# recall and mask IoU (lanesprite annotate --score-against), then replay PSNR
# of the pack built from the video alone (analyze without -a) and of the
# pack built from the hand keys, both scored by the independent ../shared/reference/replay_psnr.py
# with the hand keys of the vehicles the detector found, and how many
# vehicles each pack models.
#
#   scripts/annotate-eval.sh                 # both clips
#   scripts/annotate-eval.sh cdnet-highway   # one
#
# Needs ffmpeg and python3 with numpy (the scorer). Work files go to
# target/annotate-eval/ (packs and replays are large; not kept in git).
set -euo pipefail
cd "$(dirname "$0")/.."
clips=("$@")
[ ${#clips[@]} -eq 0 ] && clips=(cdnet-highway uk-motorway-cctv)
cargo build --quiet --release -p lanesprite
bin=target/release/lanesprite
scorer=../shared/reference/replay_psnr.py
out=target/annotate-eval
mkdir -p "$out"
for clip in "${clips[@]}"; do
  video=../shared/footage/$clip.avi
  hand=fixtures/annotations/$clip.toml
  fps=()
  [ "$clip" = cdnet-highway ] && fps=(--fps 30)
  echo "== $clip"
  "$bin" annotate -i "$video" -o "$out/$clip-auto.toml" --score-against "$hand" "${fps[@]}" \
    > "$out/$clip-annotate.log"
  grep -A100 '^against' "$out/$clip-annotate.log"
  grep '^time' "$out/$clip-annotate.log"
  # The hand keys of the vehicles found (the replay is scored on those).
  found=$(awk '/^against/{on=1;next} on && $2=="found"{print $1}' "$out/$clip-annotate.log")
  python3 - "$hand" "$out/$clip-found.toml" $found <<'EOF'
import sys, tomllib
src, dst, names = sys.argv[1], sys.argv[2], set(sys.argv[3:])
vs = [v for v in tomllib.load(open(src, "rb"))["vehicle"] if v["name"] in names]
with open(dst, "w") as f:
    for v in vs:
        f.write('[[vehicle]]\nname = "%s"\nkeys = [\n' % v["name"])
        for k in v["keys"]:
            m = (", mask = %s" % k["mask"]) if "mask" in k else ""
            f.write("  { frame = %d, window = %s%s },\n" % (k["frame"], k["window"], m))
        f.write("]\n\n")
EOF
  for which in hand auto; do
    # The hand pack from the hand keys; the automatic one from the video
    # alone (analyze without -a runs the proposer).
    keys=(-a "$hand")
    [ $which = auto ] && keys=()
    "$bin" analyze -i "$video" "${keys[@]}" -o "$out/$clip-$which.lspk" "${fps[@]}" > "$out/$clip-$which-analyze.log"
    n=$(grep -o '[0-9]* vehicles' "$out/$clip-$which-analyze.log" | head -1)
    "$bin" render --scene "$out/$clip-$which.lspk" --scenario replay --output "$out/$clip-$which.y4m" > /dev/null
    db=$(python3 "$scorer" "$video" "$out/$clip-$which.y4m" "$out/$clip-found.toml" | tail -1)
    echo "$which pack ($n): $db"
    rm -f "$out/$clip-$which.y4m"
  done
done
