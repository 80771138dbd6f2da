#!/usr/bin/env bash
# Decoding plus keyframe selection per input frame (issue 16, item 2): ours
# (keyframe_benchmark) against the same rule through OpenCV's Python bindings
# (keyframe_reference.py), both pinned to one core, in the same run, on the
# shared 7-Scenes colour frames. ROUNDS times one pass of each, alternating
# between the two processes (the machine is shared); prints the medians over
# the rounds and their ratios.
#
#   benchmarks/keyframe_benchmark.sh
#   FRAMES=400 ROUNDS=9 CORE=1 benchmarks/keyframe_benchmark.sh
#
# Environment: BUILD (build folder), DATA (the 7-Scenes folder), FRAMES,
# ROUNDS, CORE (the CPU to pin to), CV2_PATH (where cv2 and numpy are, e.g.
# `pip install --target /opt/vggt-slam/cv2-deps opencv-python-headless numpy`).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
DATA=${DATA:-$ROOT/../shared/data/sevenscenes_redkitchen}
FRAMES=${FRAMES:-221}
ROUNDS=${ROUNDS:-5}
CORE=${CORE:-0}
CV2_PATH=${CV2_PATH:-/opt/vggt-slam/cv2-deps:/opt/vggt-slam/official-deps}
BIN=$BUILD/benchmarks/keyframe_benchmark

[[ -x "$BIN" ]] || { echo "keyframe_benchmark.sh: no executable at $BIN (set BUILD)" >&2; exit 1; }
images=$(mktemp -d)
trap 'rm -rf "$images"' EXIT
# The colour frames only (the folder also holds depth PNGs).
ln -s "$DATA"/frame-*.color.jpg "$images/"

for ((round = 0; round < ROUNDS; ++round)); do
  taskset -c "$CORE" "$BIN" --image_dir "$images" --num_frames "$FRAMES" --repeats 1
  PYTHONPATH=$CV2_PATH taskset -c "$CORE" python3 "$ROOT/benchmarks/keyframe_reference.py" \
    "$images" "$FRAMES" 1
done | awk -v rounds="$ROUNDS" '
  { ms[$1, ++n[$1]] = $2; line[$1] = $0 }
  function median(name,   i, j, t, a) {
    for (i = 1; i <= n[name]; ++i) a[i] = ms[name, i]
    for (i = 1; i <= n[name]; ++i) for (j = i + 1; j <= n[name]; ++j)
      if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
    return a[int((n[name] + 1) / 2)]
  }
  END {
    o = median("ours"); c = median("colour"); p = median("python")
    printf "median of %d rounds, CPU ms per input frame: ours %.2f, colour %.2f, python %.2f\n", rounds, o, c, p
    printf "ours / python %.2f, colour / python %.2f, ours / colour %.2f\n", o / p, c / p, o / c
    print "reference: " line["python"]
  }'
