"""Reads perceive's three tables with pyarrow and prints what a notebook would see: columns
(name, Arrow type, nullable), rows, distinct run ids, file metadata, and a few aggregates."""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from parquet_table import describe  # noqa: E402

out = {}
for name in ("detections", "poses", "tracks"):
    t, d, out[name] = describe(f"{sys.argv[1]}/{name}.parquet")
    if name == "poses":
        out[name]["pose_rows"] = [
            [str(d["log_time"][i]), d["track_id"][i], d["color"][i], d["type"][i]]
            + [round(d[f"cam_{c}"][i], 9) for c in ("x", "y", "z", "qx", "qy", "qz", "qw")]
            for i in range(t.num_rows)
        ]
        out[name]["max_quat_norm_error"] = max(
            abs((x * x + y * y + z * z + w * w) ** 0.5 - 1.0)
            for x, y, z, w in zip(d["base_qx"], d["base_qy"], d["base_qz"], d["base_qw"]) if x is not None)
    if name == "detections":
        out[name]["accepted"] = sum(d["accepted"])
        out[name]["verdicts"] = sorted(set(d["verdict"]))
print(json.dumps(out))
