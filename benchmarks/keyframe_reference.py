"""Decoding plus keyframe selection through OpenCV's Python bindings, as the
authors' code does it (METHOD.md section 2): cv2.imread, cvtColor to grey,
goodFeaturesToTrack on keyframes, calcOpticalFlowPyrLK from the keyframe on
every other frame. Prints process CPU ms per input frame (median of the
passes) in keyframe_benchmark's format. Needs cv2 and numpy on sys.path
(keyframe_benchmark.sh sets PYTHONPATH).

    python3 keyframe_reference.py DIR [NUM_FRAMES [REPEATS]]
"""
import glob
import os
import statistics
import sys
import time

import cv2
import numpy as np


def run_pass(files):
    start = time.process_time()
    keyframe = corners = None
    num_keyframes = 0
    for path in files:
        gray = cv2.cvtColor(cv2.imread(path), cv2.COLOR_BGR2GRAY)
        is_keyframe = keyframe is None
        if not is_keyframe and len(corners):
            tracked, status, _ = cv2.calcOpticalFlowPyrLK(
                keyframe, gray, corners, None, winSize=(21, 21), maxLevel=3,
                criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01))
            good = status.reshape(-1) == 1
            num_tracked = int(good.sum())
            disparity = (np.linalg.norm(tracked[good] - corners[good], axis=-1).mean()
                         if num_tracked else 0.0)
            is_keyframe = num_tracked < 10 or disparity > 50.0
        elif not is_keyframe:
            is_keyframe = True  # no corners: lost track
        if is_keyframe:
            keyframe = gray
            corners = cv2.goodFeaturesToTrack(gray, 1000, 0.01, 8, blockSize=7)
            if corners is None:
                corners = np.zeros((0, 1, 2), np.float32)
            num_keyframes += 1
    return time.process_time() - start, num_keyframes


def main():
    folder = sys.argv[1]
    num_frames = int(sys.argv[2]) if len(sys.argv) > 2 else 221
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    cv2.setNumThreads(0)
    files = sorted(f for f in glob.glob(os.path.join(folder, "*"))
                   if f.lower().endswith((".png", ".jpg", ".jpeg")))[:num_frames]
    passes = [run_pass(files) for _ in range(repeats)]
    seconds = statistics.median(p[0] for p in passes)
    print(f"python {1e3 * seconds / len(files):.2f} ms/frame ({len(files)} frames, "
          f"{passes[-1][1]} keyframes, median of {repeats}, cv2 {cv2.__version__})")


if __name__ == "__main__":
    main()
