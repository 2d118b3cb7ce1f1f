"""Reads replay's five tables with pyarrow and prints what a notebook would see: columns (name,
Arrow type, nullable), rows, distinct run ids, the file metadata, and the rows of the small tables
(steps, failures, runs) as lists, for comparisons."""
import json
import sys

import pyarrow.parquet as pq

out = {}
for name in ("runs", "steps", "phases", "bricks", "failures"):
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
    if name == "steps":
        out[name]["outcomes"] = [[d["step"][i], d["outcome"][i], d["primary_label"][i], d["labels"][i]]
                                 for i in range(t.num_rows)]
    if name == "failures":
        out[name]["labels"] = [[d["step"][i], d["label"][i], d["primary"][i]] for i in range(t.num_rows)]
    if name == "runs":
        out[name]["row"] = {k: (v[0] if not hasattr(v[0], "isoformat") else v[0].isoformat()) for k, v in d.items()}
print(json.dumps(out))
