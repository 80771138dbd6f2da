#!/usr/bin/python3
"""Reads a point cloud with Open3D (an independent PLY reader) and dumps it.

Usage: read_ply_open3d.py INPUT.ply OUTPUT.bin
OUTPUT.bin holds a little-endian uint64 point count, then per point three
float64 coordinates, then per point three uint8 colours (Open3D's [0, 1]
colours times 255, rounded).
"""
import sys

import numpy as np
import open3d as o3d


def main():
    cloud = o3d.io.read_point_cloud(sys.argv[1], format="ply")
    points = np.asarray(cloud.points, dtype="<f8")
    colours = np.rint(np.asarray(cloud.colors) * 255.0).astype(np.uint8)
    if len(colours) != len(points):
        sys.exit("open3d read %d points but %d colours" % (len(points), len(colours)))
    with open(sys.argv[2], "wb") as out:
        out.write(np.uint64(len(points)).astype("<u8").tobytes())
        out.write(points.tobytes())
        out.write(colours.tobytes())


if __name__ == "__main__":
    main()
