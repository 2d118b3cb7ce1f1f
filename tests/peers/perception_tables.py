"""Reads perceive's three tables with pyarrow and prints what a notebook would see: columns
(name, Arrow type, nullable), rows, distinct run ids, file metadata, and a few aggregates."""
import json
import sys

import pyarrow.parquet as pq

out = {}
for name in ("detections", "poses", "tracks"):
    path = f"{sys.argv[1]}/{name}.parquet"
    t = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (pq.read_metadata(path).metadata or {}).items()
            if k.decode().startswith("duplo.")}
    d = t.to_pydict()
    out[name] = {
        "columns": [[f.name, str(f.type), f.nullable] for f in t.schema],
        "rows": t.num_rows,
        "run_ids": sorted(set(d["run_id"])),
        "meta": meta,
    }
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
