"""Compares two batch OUT folders in content, as pyarrow reads them, and prints JSON:

    batch_compare.py OUT_A OUT_B

{"tables": {table: {"parts_a": [...], "parts_b": [...], "rows": n, "unequal": [part, ...]}},
 "manifest": {"a": [row, ...], "b": [row, ...]}}

Parts are named by their path under OUT/<table>/ (hive partitions included); a part is unequal
when its rows differ (pyarrow Table.equals, schema metadata aside). Manifest rows are sorted by
input and carry every column except `seconds` and `finished_at` (when and how long, which differ
between any two batches)."""
import json
import os
import sys

import pyarrow.parquet as pq

TABLES = ("runs", "steps", "phases", "bricks", "failures", "evaluation")
VOLATILE = ("seconds", "finished_at")


def parts(out, table):
    root = os.path.join(out, table)
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        found += [os.path.relpath(os.path.join(dirpath, f), root)
                  for f in filenames if f.endswith(".parquet")]
    return sorted(found)


def manifest_rows(out):
    rows = []
    for part in parts(out, "manifest"):
        t = pq.read_table(os.path.join(out, "manifest", part))
        rows += t.drop_columns([c for c in VOLATILE if c in t.column_names]).to_pylist()
    return sorted(rows, key=lambda r: (r["input"], r["run_id"] or ""))


a, b = sys.argv[1], sys.argv[2]
result = {"tables": {}, "manifest": {"a": manifest_rows(a), "b": manifest_rows(b)}}
for table in TABLES:
    pa_parts, pb_parts = parts(a, table), parts(b, table)
    unequal, rows = [], 0
    for part in sorted(set(pa_parts) & set(pb_parts)):
        ta = pq.read_table(os.path.join(a, table, part))
        tb = pq.read_table(os.path.join(b, table, part))
        rows += ta.num_rows
        if not ta.equals(tb):
            unequal.append(part)
    result["tables"][table] = {"parts_a": pa_parts, "parts_b": pb_parts, "rows": rows,
                               "unequal": unequal}
print(json.dumps(result))
