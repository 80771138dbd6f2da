#!/usr/bin/env bash
# Peak RSS of `vggt-slam reconstruct` against the number of keyframes
# (issue 17: memory must not grow with the sequence). Run by hand:
#
#   benchmarks/export_memory_benchmark.sh [BUILD_DIR] [FRAMES ...]
#   STAGED=1 benchmarks/export_memory_benchmark.sh build 1000 2250
#   (defaults: build, 1000 2000; scratch in $TMPDIR, removed afterwards)
#
# STAGED=1 runs the sequence as a staged run (plan, predict, verify, then
# --stage finish) and measures the peak RSS of the finish task alone: the
# graph replayed from the cache and the streamed exports.
#
# The sequence: a 7-Scenes-format folder of links to the redkitchen frames
# played forwards, backwards, forwards... (0..399, 398..1, 0..), renumbered,
# so that the true poses stay continuous and the simulator (--predictor sim,
# no noise) gives a prediction for every frame. --min_disparity 0.001 makes
# every frame a keyframe. Retrieval and loop closure run as in any simulated
# run (the back-and-forth revisits the same places). Each length runs in its
# own process; the peak RSS is GNU time's "Maximum resident set size" (the
# report's memory.peak_rss_bytes agrees). Outputs (cache, PLY: ~3 MB per
# keyframe each) are deleted after each run.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
shift || true
lengths=("$@")
((${#lengths[@]})) || lengths=(1000 2000)
source=${VGGT_SLAM_SHARED_DIR:-$PWD/../shared}/data/sevenscenes_redkitchen
cli=$build/tools/vggt-slam
[[ -x $cli ]] || { echo "no $cli; build the vggt-slam target first" >&2; exit 1; }
scratch=$(mktemp -d "${TMPDIR:-/tmp}/vggt_slam_memory.XXXXXX")
trap 'rm -rf "$scratch"' EXIT

# Source frame of sequence position i: a triangle wave over 0..399.
source_frame() {
  local period=798 phase=$(($1 % 798))
  ((phase < 400)) && echo "$phase" || echo $((period - phase))
}

printf '%-10s %-10s %-16s %-14s %s\n' frames keyframes peak_rss_MiB export_s total_s
for n in "${lengths[@]}"; do
  dataset=$scratch/dataset_$n images=$scratch/images_$n out=$scratch/out_$n
  mkdir -p "$dataset" "$images"
  ln -s "$source/camera-intrinsics.txt" "$dataset/"
  for ((i = 0; i < n; ++i)); do
    src=$(printf '%s/frame-%06d' "$source" "$(source_frame "$i")")
    dst=$(printf 'frame-%06d' "$i")
    for ext in color.jpg depth.png pose.txt; do
      ln -s "$src.$ext" "$dataset/$dst.$ext"
    done
    ln -s "$src.color.jpg" "$images/$dst.color.jpg"
  done
  flags=(--image_path "$images" --output_path "$out" --predictor sim
    --sim_dataset_path "$dataset" --sim_noise none --min_disparity 0.001)
  if [[ ${STAGED:-0} == 1 ]]; then
    for stage in plan predict verify; do
      "$cli" reconstruct "${flags[@]}" --stage "$stage" >>"$scratch/log_$n.txt" 2>&1 ||
        { tail -20 "$scratch/log_$n.txt" >&2; exit 1; }
    done
    flags+=(--stage finish)
  fi
  /usr/bin/time -v -o "$scratch/time_$n.txt" "$cli" reconstruct "${flags[@]}" \
    >>"$scratch/log_$n.txt" 2>&1 || { tail -20 "$scratch/log_$n.txt" >&2; exit 1; }
  rss_kb=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$scratch/time_$n.txt")
  python3 - "$out/report.json" "$n" "$rss_kb" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
print(f"{sys.argv[2]:<10} {report['counts']['keyframes']:<10} "
      f"{int(sys.argv[3]) / 1024:<16.1f} {report['timings']['total_s']['export']:<14.1f} "
      f"{report['timings']['total_s']['total']:.1f}")
PY
  rm -rf "$dataset" "$images" "$out"
done
