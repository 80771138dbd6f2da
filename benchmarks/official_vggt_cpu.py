"""Stage timings of the official Python VGGT on the CPU, for the side-by-side
table of docs/toolchain.md. The official code is not part of this project:
point --official at a checkout of facebookresearch/vggt (44b3afbd) whose
`vggt` package is importable. Mirrors vggt_benchmark's CPU cases: VGGT-1B
with random weights, no point or track head, the aggregator in bf16 (or
fp32), the heads in fp32 unless --heads bf16; each case in its own process
so that its peak RSS is its own.

  python3 benchmarks/official_vggt_cpu.py --official DIR --frames 4,17 \
      --height 392 --threads 1

Prints one line per case:
  OFFICIAL <precision> S=<frames> init_s aggr wall/cpu cam wall/cpu
  depth wall/cpu peak_rss_GiB
"""

import argparse
import os
import resource
import subprocess
import sys
import time


def run_case(args):
    sys.path.insert(0, args.official)
    import torch
    from vggt.models.vggt import VGGT

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    start = time.perf_counter()
    model = VGGT(enable_point=False, enable_track=False).eval()
    low = torch.bfloat16 if args.precision == "bf16" else torch.float32
    model.aggregator.to(low)
    if args.heads == "bf16":
        model.camera_head.to(low)
        model.depth_head.to(low)
    init_s = time.perf_counter() - start
    images = torch.rand(1, args.case_frames, 3, args.height, args.width)

    def timed(work):
        wall, cpu = time.perf_counter(), time.process_time()
        out = work()
        return out, time.perf_counter() - wall, time.process_time() - cpu

    head_dtype = low if args.heads == "bf16" else torch.float32
    with torch.inference_mode():
        (tokens, patch_start), aggr_s, aggr_cpu = timed(
            lambda: model.aggregator(images.to(low)))
        tokens = [t.to(head_dtype) if t is not None else t for t in tokens]
        _, cam_s, cam_cpu = timed(lambda: model.camera_head(tokens))
        (depth, _), depth_s, depth_cpu = timed(lambda: model.depth_head(
            tokens, images=images.to(head_dtype), patch_start_idx=patch_start))
    finite = bool(torch.isfinite(depth).all())
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"OFFICIAL {args.precision}{'-heads' if args.heads == 'bf16' else ''}"
          f" S={args.case_frames} init {init_s:.1f} aggr {aggr_s:.1f}/{aggr_cpu:.1f}"
          f" cam {cam_s:.2f}/{cam_cpu:.2f} depth {depth_s:.1f}/{depth_cpu:.1f}"
          f" rss_GiB {rss:.2f}{'' if finite else ' (non-finite depth)'}",
          flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--official", required=True,
                        help="folder holding the official `vggt` package")
    parser.add_argument("--frames", default="4,17")
    parser.add_argument("--precision", default="bf16", choices=["bf16", "fp32"])
    parser.add_argument("--heads", default="fp32", choices=["fp32", "bf16"])
    parser.add_argument("--height", type=int, default=392)
    parser.add_argument("--width", type=int, default=518)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--case_frames", type=int, default=0,
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case_frames:
        run_case(args)
        return
    for frames in args.frames.split(","):
        command = [sys.executable, os.path.abspath(__file__),
                   "--case_frames", frames] + [
            f"--{name}={getattr(args, name)}"
            for name in ("official", "precision", "heads", "height", "width",
                         "threads")]
        subprocess.run(command, check=False)


if __name__ == "__main__":
    main()
