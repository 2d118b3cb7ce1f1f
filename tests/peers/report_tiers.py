"""The report's tier table and failure modes computed independently with pyarrow from a batch
OUT (hive partitions robot=/tier=): per tier, runs, succeeded and the means of the runs
columns, runtime = end - start; the average over every run; failure labels per tier and mode.
Prints them in the layout of the report's tables.json."""
import json
import sys
from collections import defaultdict

import pyarrow.dataset as ds

out = sys.argv[1]


def table(name):
    return ds.dataset(f"{out}/{name}", format="parquet", partitioning="hive").to_table().to_pylist()


def tier_of(row):
    return None if row["tier"] is None else str(row["tier"])


def metrics(rows):
    n = len(rows)
    mean = lambda key: sum(key(r) for r in rows) / n
    ok = sum(1 for r in rows if r["success"])
    return {
        "runs": n,
        "succeeded": ok,
        "success_rate": ok / n,
        "execution_accuracy": mean(lambda r: r["execution_accuracy"]),
        "planning_time_s": mean(lambda r: r["planning_time_s"]),
        "manipulation_time_s": mean(lambda r: r["manipulation_time_s"]),
        "stability_violation_rate": mean(lambda r: r["stability_violation_rate"]),
        "runtime_s": mean(lambda r: (r["end"] - r["start"]).total_seconds()),
    }


runs = table("runs")
by_tier = defaultdict(list)
for r in runs:
    by_tier[tier_of(r)].append(r)
tiers = {t: dict(tier=t, **metrics(rows)) for t, rows in by_tier.items()}

modes = defaultdict(lambda: [0, set()])
for f in table("failures"):
    m = modes[(tier_of(f), f["label"])]
    m[0] += 1
    m[1].add(f["run_id"])
failure_modes = [
    {"tier": t, "label": label, "count": c, "runs": len(ids), "rate_per_run": c / len(by_tier[t])}
    for (t, label), (c, ids) in modes.items()
]
print(json.dumps({"tiers": tiers, "average": metrics(runs), "failure_modes": failure_modes}))
