#!/usr/bin/env python3
"""Peer numbers for tests/robot_peer.rs, from Peter Corke's Robotics Toolbox for Python.

The toolbox is ~500 MB installed (numpy, scipy, matplotlib, ...), too heavy for every CI run,
so its answers are committed (tests/data/robot_rtb_peer.json) and this script regenerates them:

    python3 -m venv /tmp/rtb && /tmp/rtb/bin/pip install roboticstoolbox-python==1.5.0
    /tmp/rtb/bin/python scripts/robot_peer_rtb.py > tests/data/robot_rtb_peer.json

The robots are built in the toolbox from the same published tables src/robot/ uses (UR's CB3
UR5 standard DH; Franka's modified DH with the Franka Hand TCP), so the comparison checks our
conventions and arithmetic against an independent implementation. The toolbox's bundled
models round some parameters (its DH UR5 has d1 = 0.08946, a3 = -0.3922, d4 = 0.1091; its
Panda tool is 0.103 m), so they are not used.
"""
import json
import math
import sys

import numpy as np
import roboticstoolbox as rtb
from spatialmath import SE3

UR5_DH = [  # d, a, alpha (standard DH, UR CB3 UR5)
    (0.089159, 0.0, math.pi / 2),
    (0.0, -0.425, 0.0),
    (0.0, -0.39225, 0.0),
    (0.10915, 0.0, math.pi / 2),
    (0.09465, 0.0, -math.pi / 2),
    (0.0823, 0.0, 0.0),
]
PANDA_MDH = [  # a_{i-1}, alpha_{i-1}, d_i (Franka's modified DH; flange d = 0.107 on joint 7)
    (0.0, 0.0, 0.333),
    (0.0, -math.pi / 2, 0.0),
    (0.0, math.pi / 2, 0.316),
    (0.0825, math.pi / 2, 0.0),
    (-0.0825, -math.pi / 2, 0.384),
    (0.0, math.pi / 2, 0.0),
    (0.088, math.pi / 2, 0.107),
]
PANDA_LIMITS = [
    (-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
    (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973),
]
PANDA_READY = [0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4]


def matrix(T):
    return [[float(v) for v in row] for row in np.asarray(T)]


def main():
    ur5 = rtb.DHRobot([rtb.RevoluteDH(d=d, a=a, alpha=al) for d, a, al in UR5_DH], name="ur5")
    flange = rtb.DHRobot(
        [rtb.RevoluteMDH(a=a, alpha=al, d=d) for a, al, d in PANDA_MDH], name="panda_flange"
    )
    hand = rtb.DHRobot(
        [rtb.RevoluteMDH(a=a, alpha=al, d=d) for a, al, d in PANDA_MDH],
        name="panda_hand",
        tool=SE3.Rz(-math.pi / 4) * SE3.Tz(0.1034),
    )
    rng = np.random.default_rng(20261212)
    ur5_qs = [[0.0] * 6] + [list(rng.uniform(-math.pi, math.pi, 6)) for _ in range(40)]
    panda_qs = [[0.0] * 7, PANDA_READY] + [
        [float(rng.uniform(lo, hi)) for lo, hi in PANDA_LIMITS] for _ in range(40)
    ]
    out = {
        "generator": "scripts/robot_peer_rtb.py",
        "roboticstoolbox_version": rtb.__version__,
        "ur5": [
            {"q_rad": [float(v) for v in q], "base_from_tool0": matrix(ur5.fkine(q).A)}
            for q in ur5_qs
        ],
        "panda": [
            {
                "q_rad": [float(v) for v in q],
                "base_from_flange": matrix(flange.fkine(q).A),
                "base_from_tcp": matrix(hand.fkine(q).A),
                "jacobian_tcp_in_base": matrix(hand.jacob0(q)),
            }
            for q in panda_qs
        ],
    }
    # One record per line: diffs stay readable when the numbers are regenerated.
    lines = ["{", f' "generator": {json.dumps(out["generator"])},']
    lines.append(f' "roboticstoolbox_version": {json.dumps(out["roboticstoolbox_version"])},')
    for key in ("ur5", "panda"):
        records = [f"  {json.dumps(r)}" for r in out[key]]
        lines.append(f' "{key}": [')
        lines.append(",\n".join(records))
        lines.append(" ]," if key == "ur5" else " ]")
    lines.append("}")
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
