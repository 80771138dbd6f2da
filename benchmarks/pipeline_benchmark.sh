#!/usr/bin/env bash
# Per-stage time per keyframe of `vggt-slam reconstruct` (issue 6,
# acceptance 5) on the shared 7-Scenes colour frames, from each run's
# report.json:
#   sim   the submap simulator as predictor (everything but the network is
#         real: decoding, keyframes, graph, retrieval database, cache, export)
#   tiny  the tiny random-weight VGGT and SALAD test networks on CPU
# and, with FULL=1, the full-size VGGT-1B (random weights) in bf16 on one
# 17-frame submap through benchmarks/vggt_benchmark (minutes on a CPU), to
# compare the pipeline's own cost with the network's at full size.
# Then (issue 16, item 5) the simulator with a fixed STANDIN_S seconds per
# submap standing in for a GPU's network time (default 1.248 s, the paper's
# 3090 per 16-keyframe submap), on the 7-Scenes frames 0-399 with 16-keyframe
# submaps, three times: on one thread (--prefetch_submaps 0
# --reading_threads 1), with the reading side on a thread of its own
# (--prefetch_submaps 2 --reading_threads 1), and with the reading side
# also decoding and tracking several frames at once (--prefetch_submaps 2,
# --reading_threads READING, default 0: one per core): wall time per
# submap against the stand-in; the queue wait for the first submap (which
# no overlap can hide) and for the later ones; the wall time per submap
# without the first wait and the export (which follows the last submap);
# and per input frame and per submap the time of read, keyframe, queue
# wait, network, retrieval, verification, back end, cache and export, to
# show what the overlap hides.
# Prints markdown tables and writes them to $OUT/table.md.
#
#   benchmarks/pipeline_benchmark.sh
#   FULL=1 THREADS=2 benchmarks/pipeline_benchmark.sh
#
# Environment: BUILD (build folder), DATA (the 7-Scenes folder), OUT (work
# folder), TINY_IMAGES (images of the tiny run, stride 5), THREADS (libtorch
# threads, 0: its default), FULL (1: also the full-size network), STANDIN_S,
# READING.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
BIN=$BUILD/tools/vggt-slam
DATA=${DATA:-$ROOT/../shared/data/sevenscenes_redkitchen}
FIXTURES=${FIXTURES:-$ROOT/../shared/fixtures}
OUT=${OUT:-$BUILD/pipeline_benchmark}
TINY_IMAGES=${TINY_IMAGES:-40}
THREADS=${THREADS:-0}
FULL=${FULL:-0}
STANDIN_S=${STANDIN_S:-1.248}
READING=${READING:-0}  # 0: one per core

[[ -x "$BIN" ]] || { echo "pipeline_benchmark.sh: no executable at $BIN (set BUILD)" >&2; exit 1; }
rm -rf "$OUT"
mkdir -p "$OUT/images"
ln -s "$DATA"/frame-*.color.jpg "$OUT/images/"

"$BIN" reconstruct --quiet --image_path "$OUT/images" --output_path "$OUT/sim" \
  --predictor sim --sim_dataset_path "$DATA" --sim_noise vggt \
  --submap_size 6 --max_loops 3 --match_threshold 0.3
"$BIN" reconstruct --quiet --image_path "$OUT/images" --output_path "$OUT/tiny" \
  --model_config "$ROOT/models/configs/vggt-tiny-test.json" \
  --model_path "$FIXTURES/vggt/vggt_tiny.weights.safetensors" \
  --retrieval_model_config "$ROOT/models/configs/salad-tiny-test.json" \
  --retrieval_model_path "$FIXTURES/salad/salad_vpr_tiny.weights.safetensors" \
  --device cpu --precision fp32 --num_threads "$THREADS" \
  --image_stride 5 --max_image_count "$TINY_IMAGES" --submap_size 4

standin_flags=("--prefetch_submaps 0 --reading_threads 1"
               "--prefetch_submaps 2 --reading_threads 1"
               "--prefetch_submaps 2 --reading_threads $READING")
for run in 0 1 2; do
  # shellcheck disable=SC2086 # the flags are words
  "$BIN" reconstruct --quiet --image_path "$OUT/images" --output_path "$OUT/standin$run" \
    --predictor sim --sim_dataset_path "$DATA" --sim_noise vggt --sim_network_s "$STANDIN_S" \
    --submap_size 16 --max_loops 1 ${standin_flags[$run]}
done

full_seconds=""
if [[ "$FULL" == 1 ]]; then
  [[ -x "$BUILD/benchmarks/vggt_benchmark" ]] || { echo "pipeline_benchmark.sh: build vggt_benchmark first" >&2; exit 1; }
  "$BUILD/benchmarks/vggt_benchmark" --frames 17 --precisions bf16 --height 392 \
    --threads "$THREADS" | tee "$OUT/vggt_1b.txt"
  full_seconds=$OUT/vggt_1b.txt
fi

python3 - "$OUT" "$full_seconds" "$STANDIN_S" <<'EOF' | tee "$OUT/table.md"
import json, os, re, sys
out, full, standin = sys.argv[1], sys.argv[2], float(sys.argv[3])
runs = {name: json.load(open(os.path.join(out, name, "report.json"))) for name in ("sim", "tiny")}
stages = ["image_reading", "keyframe_selection", "preprocessing", "network", "retrieval",
          "verification", "optimisation", "cache", "export", "total"]
print("| stage (ms per keyframe) | simulator | tiny VGGT + SALAD |")
print("|---|---:|---:|")
for stage in stages:
    cells = ["%.1f" % (1000 * runs[name]["timings"]["per_keyframe_s"][stage]) for name in runs]
    print("| %s | %s |" % (stage, " | ".join(cells)))
for name, run in runs.items():
    c = run["counts"]
    print("\n%s: %d images, %d keyframes, %d submaps, %d/%d loops accepted, peak RSS %.2f GiB, cache %.1f MB (%s)"
          % (name, c["images"], c["keyframes"], c["submaps"], c["loops_accepted"], c["loop_candidates"],
             run["memory"]["peak_rss_bytes"] / 2**30, run["memory"]["cache_bytes"] / 1e6, run["predictor"]))
runs = (0, 1, 2)
standins = {p: json.load(open(os.path.join(out, "standin%d" % p, "report.json"))) for p in runs}
print("\nStand-in network of %.3f s per submap (16 keyframes), frames 0-399:\n" % standin)
print("| | one thread | reading thread ahead | ahead, frames tracked at once |")
print("|---|---:|---:|---:|")
submaps = {p: run["counts"]["submaps"] for p, run in standins.items()}
frames = {p: run["counts"]["frames_read"] for p, run in standins.items()}
wall = {p: run["timings"]["total_s"]["total"] for p, run in standins.items()}
print("| submaps | %s |" % " | ".join("%d" % submaps[p] for p in runs))
print("| wall s per submap | %s |" % " | ".join("%.3f" % (wall[p] / submaps[p]) for p in runs))
print("| ratio to the stand-in | %s |" % " | ".join("%.3f" % (wall[p] / submaps[p] / standin) for p in runs))
# What no overlap can hide: the wait for the first submap's keyframes and
# the export after the last; what is left is the pipeline's own cost per
# submap, with the later submaps' waits measured in it.
first = {p: run["timings"]["total_s"]["input_wait_first"] for p, run in standins.items()}
later = {p: run["timings"]["total_s"]["input_wait"] - first[p] for p, run in standins.items()}
export = {p: run["timings"]["total_s"]["export"] for p, run in standins.items()}
print("| first submap's queue wait, s | %s |" % " | ".join("%.3f" % first[p] for p in runs))
print("| later submaps' queue wait, ms/submap | %s |" % " | ".join(
    "%.1f" % (1000 * later[p] / max(submaps[p] - 1, 1)) for p in runs))
steady = {p: (wall[p] - first[p] - export[p]) / submaps[p] for p in runs}
print("| wall s per submap without the first wait and the export | %s |" % " | ".join(
    "%.3f (%.3fx)" % (steady[p], steady[p] / standin) for p in runs))
# Read and keyframe are summed over the reading threads.
for stage, label in [("image_reading", "read"), ("keyframe_selection", "keyframe"), ("input_wait", "queue wait"),
                     ("network", "network"), ("retrieval", "retrieval"), ("verification", "verification"),
                     ("optimisation", "back end"), ("cache", "cache"), ("export", "export")]:
    cells = []
    for p in runs:
        seconds = standins[p]["timings"]["total_s"][stage]
        cells.append("%.2f ms/frame, %.1f ms/submap" % (1000 * seconds / frames[p], 1000 * seconds / submaps[p]))
    print("| %s | %s |" % (label, " | ".join(cells)))
if full:
    text = open(full).read()
    print("\nVGGT-1B bf16, 17 frames (benchmarks/vggt_benchmark):\n\n" + text)
EOF
