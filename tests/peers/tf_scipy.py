"""Reference TF lookups with numpy and scipy, for tests/sync.rs.

Reads one JSON object from the file named by its argument:
  {"edges": {"NAME": {"static": bool, "times": [ns relative to a base, ...],
                      "translations": [[x, y, z], ...], "quaternions": [[x, y, z, w], ...]}},
   "queries": [{"time": ns, "chain": [["NAME", inverted], ...]}]}
and prints {"scipy": version, "results": [{"translation": [...], "quaternion": [x, y, z, w]}]}.

Each query's transform is the product, left to right, of its chain's edges (each
parent_from_child, inverted where asked), every edge evaluated at the query time:
translation by numpy.interp, rotation by scipy.spatial.transform.Slerp. The chain is spelled
out by the test, so no tree walking is shared with the code under test.
"""

import json
import sys

import numpy as np
import scipy
from scipy.spatial.transform import Rotation, Slerp


def edge_at(edge, t):
    """(translation, Rotation) of parent_from_child at time t."""
    if edge["static"]:
        return np.array(edge["translations"][0]), Rotation.from_quat(edge["quaternions"][0])
    times = np.array(edge["times"], dtype=float)
    trans = np.array(edge["translations"], dtype=float)
    translation = np.array([np.interp(t, times, trans[:, k]) for k in range(3)])
    rotation = Slerp(times, Rotation.from_quat(edge["quaternions"]))([t])[0]
    return translation, rotation


def compose(chain, edges, t):
    translation = np.zeros(3)
    rotation = Rotation.identity()
    for name, inverted in chain:
        p, r = edge_at(edges[name], t)
        if inverted:
            r = r.inv()
            p = -r.apply(p)
        # (translation, rotation) * (p, r)
        translation = translation + rotation.apply(p)
        rotation = rotation * r
    return translation, rotation


def main():
    with open(sys.argv[1], encoding="utf-8") as f:
        request = json.load(f)
    edges = request["edges"]
    results = []
    for q in request["queries"]:
        translation, rotation = compose(q["chain"], edges, float(q["time"]))
        results.append(
            {"translation": translation.tolist(), "quaternion": rotation.as_quat().tolist()}
        )
    json.dump({"scipy": scipy.__version__, "results": results}, sys.stdout)


if __name__ == "__main__":
    main()
