#!/usr/bin/env bash
# Staged reconstruct (issue 17): wall time of one set run as plan, predict,
# verify and finish with 1, 2 and 4 shards through `vggt-slam batch --engine
# local` (as many workers as shards), against the one-process run of the same
# set, timed in the same session; and the per-task overhead: a predict task
# that finds its shard done (process start, listing, fingerprint, model
# loading, lock), the fixed cost every array task pays before any network
# work. Two predictors:
#   sim   the submap simulator, with SIM_NETWORK_S seconds per submap as a
#         stand-in for a GPU's network time (default 1.248, the paper's 3090)
#   tiny  the tiny random-weight VGGT and SALAD test networks on CPU, one
#         libtorch thread per task
# The machine's cores limit what N workers can gain here (2 on the dev
# machines); docs/cluster.md gives the model for N GPUs.
#
#   benchmarks/staged_benchmark.sh
#   SHARDS="1 2 4" SIM_NETWORK_S=0.5 benchmarks/staged_benchmark.sh
#
# Environment: BUILD (build folder), DATA (the 7-Scenes folder), FIXTURES,
# OUT (work folder), SHARDS, SIM_NETWORK_S, TINY_STRIDE (frame stride of the
# tiny run).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$ROOT/build}
BIN=$BUILD/tools/vggt-slam
DATA=${DATA:-$ROOT/../shared/data/sevenscenes_redkitchen}
FIXTURES=${FIXTURES:-$ROOT/../shared/fixtures}
OUT=${OUT:-$BUILD/staged_benchmark}
SHARDS=${SHARDS:-1 2 4}
SIM_NETWORK_S=${SIM_NETWORK_S:-1.248}
TINY_STRIDE=${TINY_STRIDE:-5}

[[ -x "$BIN" ]] || { echo "staged_benchmark.sh: no executable at $BIN (set BUILD)" >&2; exit 1; }
rm -rf "$OUT" && mkdir -p "$OUT/sim_images" "$OUT/tiny_images"
ln -s "$DATA"/frame-*.color.jpg "$OUT/sim_images/"
i=0
for frame in "$DATA"/frame-*.color.jpg; do
  (( i++ % TINY_STRIDE == 0 )) && ln -s "$frame" "$OUT/tiny_images/"
done

sim_flags="--predictor sim --sim_dataset_path $DATA --sim_noise vggt --submap_size 4 --max_loops 1 --sim_network_s $SIM_NETWORK_S --quiet"
tiny_flags="--model_config $ROOT/models/configs/vggt-tiny-test.json \
--model_path $FIXTURES/vggt/vggt_tiny.weights.safetensors \
--retrieval_model_config $ROOT/models/configs/salad-tiny-test.json \
--retrieval_model_path $FIXTURES/salad/salad_vpr_tiny.weights.safetensors \
--device cpu --precision fp32 --num_threads 1 --submap_size 4 --quiet"

seconds() { local start=$1; echo "$(date +%s.%N) - $start" | bc; }

printf '| predictor | run | wall s | speed-up | submaps |\n|---|---|---|---|---|\n' | tee "$OUT/table.md"
for predictor in sim tiny; do
  flags_var=${predictor}_flags
  flags=${!flags_var}
  images=$OUT/${predictor}_images
  start=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$BIN" reconstruct --image_path "$images" --output_path "$OUT/$predictor.single" $flags >/dev/null
  single=$(seconds "$start")
  submaps=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['counts']['submaps'])" "$OUT/$predictor.single/report.json")
  printf '| %s | one process | %.2f | 1.00 | %s |\n' "$predictor" "$single" "$submaps" | tee -a "$OUT/table.md"
  for n in $SHARDS; do
    manifest=$OUT/$predictor.$n.tsv
    printf '%s\t%s\t%s\n' "$images" "$OUT/$predictor.staged.$n" "$flags" > "$manifest"
    start=$(date +%s.%N)
    "$BIN" batch --engine local --shards "$n" --workers "$n" --quiet --manifest "$manifest" >/dev/null
    wall=$(seconds "$start")
    cmp -s "$OUT/$predictor.single/trajectory_tum.txt" "$OUT/$predictor.staged.$n/trajectory_tum.txt" \
      || { echo "staged_benchmark.sh: $predictor with $n shards differs from the one-process run" >&2; exit 1; }
    printf '| %s | %d shards | %.2f | %.2f | %s |\n' "$predictor" "$n" "$wall" "$(echo "$single / $wall" | bc -l)" "$submaps" | tee -a "$OUT/table.md"
  done
  # Per-task overhead: a predict task whose shard is done, median of 5.
  for ((r = 0; r < 5; ++r)); do
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    "$BIN" reconstruct --image_path "$images" --output_path "$OUT/$predictor.staged.1" $flags \
      --resume 1 --stage predict --shard 0/1 >/dev/null
    seconds "$start"
  done | sort -n | sed -n 3p | xargs printf "| %s | per-task overhead (median of 5) | %.3f | | |\n" "$predictor" | tee -a "$OUT/table.md"
done
echo "wrote $OUT/table.md"
