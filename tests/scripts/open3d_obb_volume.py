"""Prints the volume of Open3D's oriented bounding box of each point file.

Usage: open3d_obb_volume.py POINTS.txt...   (one "x y z" line per point)
The independent reference of src/objects/box_test.cc.
"""
import sys

import numpy as np
import open3d as o3d

for path in sys.argv[1:]:
    points = np.loadtxt(path, ndmin=2)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    print(repr(cloud.get_oriented_bounding_box().volume()))
