"""Reads replay's five tables with pyarrow and prints what a notebook would see: columns (name,
Arrow type, nullable), rows, distinct run ids, the file metadata, and the rows of the small tables
(steps, failures, runs) as lists, for comparisons."""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from parquet_table import describe  # noqa: E402

out = {}
for name in ("runs", "steps", "phases", "bricks", "failures", "evaluation"):
    if name == "evaluation" and not os.path.exists(f"{sys.argv[1]}/{name}.parquet"):
        continue
    t, d, out[name] = describe(f"{sys.argv[1]}/{name}.parquet")
    if name == "steps":
        out[name]["outcomes"] = [[d["step"][i], d["outcome"][i], d["primary_label"][i], d["labels"][i]]
                                 for i in range(t.num_rows)]
    if name == "failures":
        out[name]["labels"] = [[d["step"][i], d["label"][i], d["primary"][i]] for i in range(t.num_rows)]
    if name == "evaluation":
        out[name]["steps"] = [[d["step"][i], d["truth_label"][i], d["predicted_label"][i]]
                              for i in range(t.num_rows) if d["kind"][i] == "step"]
    if name == "runs":
        out[name]["row"] = {k: (v[0] if not hasattr(v[0], "isoformat") else v[0].isoformat()) for k, v in d.items()}
print(json.dumps(out))
