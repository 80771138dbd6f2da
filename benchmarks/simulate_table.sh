#!/usr/bin/env bash
# The paper's Table I comparison on simulated submaps: Sim(3) ATE (m) of the
# six shared TUM fr1 ground truths x three inter-submap alignments x loop
# closures off/on, mean and standard deviation over seeds, with
# `vggt-slam simulate --noise vggt` (docs/simulator.md). Prints a markdown
# table and writes it to $OUT/table.md.
#
#   benchmarks/simulate_table.sh                      # defaults below
#   SEEDS="0 1" JOBS=1 benchmarks/simulate_table.sh   # quicker
#
# Environment: BIN (vggt-slam binary), DATA (folder with the
# rgbd_dataset_freiburg1_* folders), OUT (work folder), SEEDS, JOBS (parallel
# runs), SUBMAP_SIZE (the paper's TUM table uses 32), EXTRA (more simulate
# flags, e.g. "--min_translation_m 0.2 --min_rotation_deg 8" for fewer
# keyframes).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${BIN:-$ROOT/build/tools/vggt-slam}
DATA=${DATA:-$ROOT/../shared/data/tum_fr1}
OUT=${OUT:-$ROOT/build/simulate_table}
SEEDS=${SEEDS:-"0 1 2 3 4"}
JOBS=${JOBS:-2}
SUBMAP_SIZE=${SUBMAP_SIZE:-32}
EXTRA=${EXTRA:-}
SEQUENCES="360 desk floor plant rpy xyz"
ALIGNMENTS="calib-scale sim3 sl4-points"

[[ -x "$BIN" ]] || { echo "simulate_table.sh: no executable at $BIN (set BIN)" >&2; exit 1; }
mkdir -p "$OUT"

# One line per run: sequence alignment loops seed.
jobs_file="$OUT/jobs.txt"
: > "$jobs_file"
for sequence in $SEQUENCES; do
  for alignment in $ALIGNMENTS; do
    for loops in 0 1; do
      for seed in $SEEDS; do
        echo "$sequence $alignment $loops $seed" >> "$jobs_file"
      done
    done
  done
done

run_one() {
  local sequence=$1 alignment=$2 loops=$3 seed=$4
  local dir="$OUT/runs/${sequence}_${alignment}_loops${loops}_seed${seed}"
  [[ -f "$dir/report.json" ]] && return 0  # resume
  mkdir -p "$dir.tmp"
  # sl4-points keeps VGGT-SLAM 1.0's behaviour on ill-conditioned overlaps
  # (use the estimate and go on) instead of stopping.
  if "$BIN" simulate \
      --trajectory_path "$DATA/rgbd_dataset_freiburg1_$sequence/groundtruth.txt" \
      --output_path "$dir.tmp" --overwrite 1 --noise vggt --seed "$seed" \
      --submap_size "$SUBMAP_SIZE" --alignment "$alignment" \
      --loop_closures "$loops" --on_degenerate use-estimate $EXTRA \
      > "$dir.tmp/stdout.txt" 2> "$dir.tmp/stderr.txt"; then
    rm -rf "$dir"; mv "$dir.tmp" "$dir"
  else
    rm -rf "$dir.failed"; mv "$dir.tmp" "$dir.failed"
  fi
}
export -f run_one
export BIN DATA OUT SUBMAP_SIZE EXTRA

start=$(date +%s)
xargs -P "$JOBS" -L 1 bash -c 'run_one "$@"' _ < "$jobs_file"
echo "simulate_table.sh: $(wc -l < "$jobs_file") runs in $(( $(date +%s) - start )) s" >&2

python3 - "$OUT" "$SEQUENCES" "$ALIGNMENTS" "$SEEDS" > "$OUT/table.md" <<'PY'
import json, math, os, sys
out, sequences, alignments, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4].split()
names = {"calib-scale": "calib-scale (2.0)", "sim3": "sim3 (1.0 Sim(3))", "sl4-points": "sl4-points (1.0 SL(4))"}

def stats(values):
    mean = sum(values) / len(values)
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))

rows, keyframes = [], {}
for alignment in alignments:
    for loops in ("0", "1"):
        cells, means, failed = [], [], 0
        for sequence in sequences:
            values = []
            for seed in seeds:
                base = os.path.join(out, "runs", f"{sequence}_{alignment}_loops{loops}_seed{seed}")
                path = os.path.join(base, "report.json")
                if not os.path.exists(path):
                    failed += 1
                    continue
                report = json.load(open(path))
                values.append(report["ate_sim3_m"]["rmse"])
                keyframes[sequence] = report["counts"]["keyframes"]
            if values:
                mean, std = stats(values)
                means.append(mean)
                cells.append(f"{mean:.3f} ± {std:.3f}" + ("" if len(values) == len(seeds) else f" ({len(seeds) - len(values)} failed)"))
            else:
                cells.append("failed")
        average = f"{sum(means) / len(means):.3f}" if len(means) == len(sequences) else "-"
        rows.append((f"{names[alignment]}, loops {'on' if loops == '1' else 'off'}", cells, average))

print(f"Sim(3) ATE RMSE (m), mean ± std over seeds {' '.join(seeds)}; --noise vggt.\n")
print("| method | " + " | ".join(f"fr1/{s} ({keyframes.get(s, '?')} kf)" for s in sequences) + " | avg |")
print("|---" * (len(sequences) + 2) + "|")
for name, cells, average in rows:
    print(f"| {name} | " + " | ".join(cells) + f" | {average} |")
PY
cat "$OUT/table.md"
