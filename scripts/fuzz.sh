#!/usr/bin/env bash
# Fuzz the hostile-input surfaces with cargo-fuzz (libFuzzer, nightly).
#
#   scripts/fuzz.sh TARGET|all [SECONDS]   run each target SECONDS (default 600),
#                                          one after another; new inputs go to
#                                          fuzz/work/TARGET (not committed)
#   scripts/fuzz.sh --ci                   every target 30 s on the committed
#                                          corpus only (nothing is written to it)
#   scripts/fuzz.sh --seeds                regenerate the seed inputs in
#                                          fuzz/corpus/ from the fixtures
#
# Targets: pack_render, annotation, y4m, scenario (1 s and 256 MB per
# input, compiled under 1/16 of the runtime's start-up budget: this build
# is ~10x slower, see fuzz_targets/scenario.rs). A crash, timeout or
# out-of-memory exits non-zero and leaves the input in
# fuzz/artifacts/TARGET/; make it a regression test
# (tests/tests/fuzz_regressions.rs) before fixing. Needs `cargo +nightly`
# and `cargo install cargo-fuzz`. Each run ends with a line
#   fuzz TARGET: N execs in S s (E exec/s), corpus C inputs
set -euo pipefail
cd "$(dirname "$0")/.."
TARGETS=(pack_render annotation y4m scenario)

seeds() {
    python3 - <<'PY'
import glob, os, struct
root = "fuzz/corpus"
def put(target, name, data):
    d = os.path.join(root, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)
toy = open("fixtures/toy/toy-yuv420.lspk", "rb").read()
# [k, flags, frame lo, frame hi, band y0, band rows] + pack
for name, ctl in {
    "toy-all-levels": [255, 0x06, 10, 0, 3, 7],
    "toy-k0-nearest": [0, 0x00, 25, 0, 0, 1],
    "toy-k2-bilinear-reseal": [2, 0x03, 40, 0, 11, 200],
    "toy-onto-buffer-offset": [5, 0x0c | 0x50, 18, 0, 5, 2],
    "toy-far-off-screen": [9, 0x16, 30, 0, 1, 30],
}.items():
    put("pack_render", name, bytes(ctl) + toy)
for p in sorted(glob.glob("fixtures/annotations/*.toml")) + ["fixtures/synth/annotations.toml"]:
    put("annotation", os.path.basename(os.path.dirname(p)) + "-" + os.path.basename(p),
        b"\x00" + open(p, "rb").read())
put("annotation", "design-example.toml", b"\x00" + b'''[[vehicle]]
name = "car-1"
keys = [
  { frame = 12, window = [300, 40, 330, 62], mask = [[302,44],[328,44],[329,61],[301,61]] },
  { frame = 40, window = [280, 90, 330, 130] },
  { frame = 70, window = [230, 190, 320, 260] },
]
''')
def labelme(shapes, image="frame.png"):
    body = ",\n".join(
        '    {"label": "%s", "points": %s, "shape_type": "%s"}' % (l, pts, t) for l, pts, t in shapes)
    return ('{\n  "version": "5.2.1",\n  "shapes": [\n%s\n  ],\n  "imagePath": "%s",\n'
            '  "imageWidth": 64, "imageHeight": 48\n}\n' % (body, image)).encode()
docs = []
for i in range(3):
    x = 4 + 6 * i
    docs.append(labelme([
        ("car", "[[%d, 5], [%d, 15]]" % (x, x + 12), "rectangle"),
        ("car", "[[%d, 6], [%d, 6], [%d, 14], [%d, 14]]" % (x + 1, x + 11, x + 11, x + 1), "polygon"),
        ("van", "[[%d, 30], [%d, 30], [%d, 40]]" % (40 - x, 50 - x, 45 - x), "polygon"),
    ], "img_%04d.png" % (3 * i)))
put("annotation", "labelme-named", b"\x03" + b"\x00".join(docs))
put("annotation", "labelme-imagepath", b"\x01" + b"\x00".join(docs))
def y4m(header, frames, frame_header=b"FRAME\n"):
    return header + b"\n" + b"".join(frame_header + f for f in frames)
def ramp(n, k):
    return bytes((i * 7 + k * 13) % 256 for i in range(n))
put("y4m", "mono-8x6", y4m(b"YUV4MPEG2 W8 H6 F25:1 Ip A1:1 Cmono", [ramp(48, k) for k in range(3)]))
put("y4m", "420-8x8", y4m(b"YUV4MPEG2 W8 H8 F30000:1001 It A0:0 C420jpeg XYSCSS=420JPEG",
                         [ramp(96, k) for k in range(2)]))
put("y4m", "420-odd-5x3-no-c", y4m(b"YUV4MPEG2 W5 H3", [ramp(15 + 2 * 6, k) for k in range(2)]))
put("y4m", "444-4x4", y4m(b"YUV4MPEG2 W4 H4 F25:1 C444", [ramp(48, k) for k in range(2)]))
put("y4m", "mono-frame-params", y4m(b"YUV4MPEG2 W4 H2 Cmono", [ramp(8, k) for k in range(2)],
                                   b"FRAME Ixyz\n"))
put("y4m", "truncated", y4m(b"YUV4MPEG2 W8 H6 Cmono", [ramp(48, 0), ramp(20, 1)]))
for p in sorted(glob.glob("fixtures/scenarios/*.toml")):
    put("scenario", os.path.basename(p), open(p, "rb").read())
put("scenario", "design-minimal.toml", b'''frames = 300
seed = 1
[[instance]]
model = "toy-1"
lane = "toy-1"
start = 0
t0 = 12.0
speed = 1.0
offset = [0, 0]
events = [ { at = 100, speed = 0.0 }, { at = 160, speed = -1.0 } ]
''')
put("scenario", "named-events.toml", b'''frames = 120
[[instance]]
model = "toy-0"
lane = "toy-2"
events = [ { at = 10, kind = "stop" }, { at = 40, kind = "resume" }, { at = 60, kind = "reverse" } ]
''')
PY
}

run() { # target seconds mode
    local t=$1 secs=$2 mode=$3 log dirs
    log=$(mktemp)
    if [ "$mode" = ci ]; then
        # A scratch corpus first (libFuzzer writes new inputs to the first
        # directory), the committed one read only.
        local work
        work=$(mktemp -d)
        dirs=("$work" "fuzz/corpus/$t")
    else
        mkdir -p "fuzz/work/$t"
        dirs=("fuzz/work/$t" "fuzz/corpus/$t")
    fi
    mkdir -p "fuzz/artifacts/$t"
    # The scenario-to-frames path has its cost bounded (issue 13): an input
    # that takes over 1 s or 256 MB is a finding. The others keep the
    # generous defaults (a whole pack or video per input).
    local limits=(-timeout=20 -rss_limit_mb=2560)
    [ "$t" = scenario ] && limits=(-timeout=1 -rss_limit_mb=256)
    # The run's own status, not the filter's: a target that does not build
    # (cargo fuzz exits non-zero) fails the run.
    local rc=0
    (cd fuzz && cargo +nightly fuzz run "$t" "${dirs[@]/#fuzz\//}" -- \
        -max_total_time="$secs" "${limits[@]}" -print_final_stats=1 \
        -artifact_prefix="artifacts/$t/") >"$log" 2>&1 || rc=$?
    grep -E "^(#[0-9]+ *(INITED|DONE)|==|SUMMARY|thread|panicked|Done|error)" "$log" || true
    grep -q "ERROR: libFuzzer\|panicked\|deadly signal\|SUMMARY: " "$log" && rc=1
    local runs per secs_done corpus
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    per=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    secs_done=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
    corpus=$(grep -Eo 'corp: [0-9]+' "$log" | tail -1 | grep -Eo '[0-9]+' || echo "?")
    echo "fuzz $t: ${runs:-?} execs in ${secs_done:-?} s (${per:-?} exec/s), corpus ${corpus} inputs"
    rm -f "$log"
    [ "$mode" = ci ] && rm -rf "${dirs[0]}"
    return "$rc"
}

case "${1:-}" in
    --seeds) seeds; exit 0 ;;
    --ci) mode=ci; secs=30; set -- all ;;
    ""|-h|--help) sed -n '2,20p' "$0"; exit 2 ;;
    *) mode=run; secs=${2:-600} ;;
esac
if [ "$1" = all ]; then list=("${TARGETS[@]}"); else list=("$1"); fi
failed=0
for t in "${list[@]}"; do
    run "$t" "$secs" "$mode" || failed=1
done
exit "$failed"
