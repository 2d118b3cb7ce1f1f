"""Open3D's point-to-plane ICP on the cases our detector registered (issue 9, "Side by side
with a peer"), against our own result on the same inputs.

Reads the JSON of `examples/perception_peer_dump.rs`: per detection matched to a true brick,
the region's points (camera frame), the pose our ICP started from, our result and time, the
true pose; per brick type, the model points and normals. Runs
`o3d.pipelines.registration.registration_icp` with `TransformationEstimationPointToPlane`
from the same start, against the same model points with their normals, in our two stages
(8 mm correspondences for at most 10 iterations, then 4 mm for at most 20), timing the two calls
together (the median of 7 runs per case), and prints a markdown table: median translation and
rotation error against the truth (rotation over the type's yaw symmetry), the share within 2 mm
and 2 deg, and the median time per instance. Two more rows for reading it: Open3D made to run
every iteration (its default stops a stage once fitness and RMSE change by under 1e-6), and the
start pose itself.

Our ICP registers scene points onto the model (model_from_camera); Open3D's source is the
scene and its target the model, so its transformation is model_from_camera too.

python benches/perception_open3d.py DUMP.json
"""

import json
import os
import statistics
import sys
import time

import numpy as np
import open3d as o3d

RUNS = 7


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def angle_deg(a, b):
    cos = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def errors(pose, truth, order):
    """Translation (m) and rotation (deg, over the yaw symmetry's twins) of pose against truth."""
    t = float(np.linalg.norm(pose[:3, 3] - truth[:3, 3]))
    r = min(
        angle_deg(pose[:3, :3] @ rot_z(2.0 * np.pi * k / order), truth[:3, :3])
        for k in range(order)
    )
    return t, r


def open3d_icp(source, target, start, stages, relative=1e-6):
    """Our two stages with Open3D: camera_from_model from camera_from_model `start`. Open3D
    stops a stage early when fitness and RMSE change by less than `relative` (its default
    1e-6); 0 runs every iteration."""
    reg = o3d.pipelines.registration
    estimation = reg.TransformationEstimationPointToPlane()
    current = np.linalg.inv(start)
    for stage in stages:
        result = reg.registration_icp(
            source,
            target,
            stage["max_correspondence_m"],
            current,
            estimation,
            reg.ICPConvergenceCriteria(
                relative_fitness=relative,
                relative_rmse=relative,
                max_iteration=stage["max_iterations"],
            ),
        )
        current = result.transformation
    return np.linalg.inv(current)


def timed_icp(source, target, start, stages, relative):
    """The pose and the median seconds of `RUNS` runs of `open3d_icp`."""
    times = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        pose = open3d_icp(source, target, start, stages, relative)
        times.append(time.perf_counter() - t0)
    return pose, statistics.median(times)


def summary(name, errs, times):
    t = [e[0] for e in errs]
    r = [e[1] for e in errs]
    within = sum(1 for a, b in errs if a <= 0.002 and b <= 2.0) / len(errs)
    time_us = f"{statistics.median(times) * 1e6:.0f}" if times else "-"
    return (
        f"| {name} | {statistics.median(t) * 1e3:.3f} | {statistics.median(r):.3f} "
        f"| {np.percentile(t, 90) * 1e3:.3f} | {np.percentile(r, 90):.3f} "
        f"| {within:.3f} | {time_us} |"
    )


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: perception_open3d.py DUMP.json")
    with open(sys.argv[1]) as f:
        dump = json.load(f)
    stages = dump["icp"]["stages"]
    targets = []
    for m in dump["models"]:
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(m["points"])))
        pc.normals = o3d.utility.Vector3dVector(np.array(m["normals"]))
        targets.append((pc, m["symmetry"]))
    if not dump["cases"]:
        sys.exit("no cases in the dump")
    ours_err, ours_t, start_err = [], [], []
    o3d_err, o3d_t, full_err, full_t = [], [], [], []
    for case in dump["cases"]:
        target, order = targets[case["model"]]
        source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(case["scene"])))
        start = np.array(case["start"])
        truth = np.array(case["truth"])
        pose, seconds = timed_icp(source, target, start, stages, 1e-6)
        o3d_err.append(errors(pose, truth, order))
        o3d_t.append(seconds)
        pose, seconds = timed_icp(source, target, start, stages, 0.0)
        full_err.append(errors(pose, truth, order))
        full_t.append(seconds)
        ours_err.append(errors(np.array(case["ours"]), truth, order))
        ours_t.append(case["ours_icp_s"])
        start_err.append(errors(start, truth, order))
    threads = os.environ.get("OMP_NUM_THREADS", "default")
    print(
        f"{len(dump['cases'])} instances on {dump['frames']} frames of {dump['recording']}; "
        f"open3d {o3d.__version__}, OMP_NUM_THREADS={threads}"
    )
    print()
    print("| pose | median error (mm) | median error (deg) | p90 (mm) | p90 (deg) "
          "| within 2 mm and 2 deg | median ICP time per instance (us) |")
    print("|---|---|---|---|---|---|---|")
    print(summary("ours (`frame::register`)", ours_err, ours_t))
    print(summary("Open3D `registration_icp`, point-to-plane", o3d_err, o3d_t))
    print(summary("Open3D, every iteration (no early stop)", full_err, full_t))
    print(summary("the start pose (top face and box, before ICP)", start_err, []))
    ratio = statistics.median(o3d_t) / statistics.median(ours_t)
    per_case = statistics.median(o / u for o, u in zip(o3d_t, ours_t))
    print()
    print(f"Open3D / ours time: {ratio:.1f}x (ratio of medians), {per_case:.1f}x (median of "
          f"per-instance ratios)")


if __name__ == "__main__":
    main()
