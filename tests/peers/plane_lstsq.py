"""Least-squares plane of a point set by numpy's SVD: the normal is the singular vector of the
centred points with the smallest singular value, turned to face the origin (the camera); the
offset d is such that n . x + d = 0. Reads a JSON list of [x, y, z] from the file named on the
command line, prints {"normal": [..], "offset": d}."""
import json
import sys

import numpy as np

points = np.asarray(json.load(open(sys.argv[1])), dtype=float)
centroid = points.mean(axis=0)
_, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
normal = vt[-1]
offset = -float(normal @ centroid)
if offset < 0:  # the camera (the origin) on the normal's side: n . 0 + d > 0
    normal, offset = -normal, -offset
print(json.dumps({"normal": normal.tolist(), "offset": offset}))
