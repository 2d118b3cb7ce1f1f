#!/usr/bin/env python3
"""Writes notebooks/analysis.ipynb (without outputs) from the cells below, so the notebook's
source is reviewable Python and the committed JSON never carries outputs.

    python notebooks/make_analysis.py        # rewrites notebooks/analysis.ipynb

Cells tagged `tier-table`, `failure-modes-plot` and `timeline-plot` are the ones
tests/peers/run_notebook.py checks after executing the notebook.
"""
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

CELLS = [
    ("md", None, """\
# A batch of replayed runs

This notebook reads what `duplo-batch batch INPUT... -o OUT` wrote and shows the three views one
looks at first: the tier table, the failure modes per tier, and one failed run's phase timeline.

`OUT` is taken from the environment variable `DUPLO_BATCH_OUT` (default `out/batch`, relative to
where Jupyter runs). Each table lies in `OUT/<table>/robot=R/tier=T/<run_id>.parquet`, one part per
run; polars reads a table's parts as one frame with `robot` and `tier` columns from the paths
(hive partitioning). The columns are documented in `schemas/replay/*.json`."""),
    ("code", None, """\
import os
from pathlib import Path

import matplotlib.pyplot as plt
import polars as pl

OUT = Path(os.environ.get("DUPLO_BATCH_OUT", "out/batch"))


def table(name):
    \"\"\"One of the batch's tables (runs, steps, phases, bricks, failures, evaluation), read from
    all its parts, with the partition columns robot and tier as text.\"\"\"
    frame = pl.scan_parquet(OUT / name / "**/*.parquet", hive_partitioning=True).collect()
    return frame.with_columns(pl.col("robot").cast(pl.Utf8), pl.col("tier").cast(pl.Utf8))


runs = table("runs")
print(f"{runs.height} runs in {OUT}")"""),
    ("md", None, """\
## The tier table

Per benchmark tier, over its runs: the success rate (every target brick placed, none off the main
structure), the mean execution accuracy (fraction of the target's connections realised
accurately), the mean planning time (PLAN and PERCEIVE phases) and manipulation time (first motion
to the last release), and the mean stability violation rate (fraction of the bricks in the
assembly area not connected to the main structure) — the layout of the reference work's
Table 5.2."""),
    ("code", "tier-table", """\
tier_table = (
    runs.group_by("tier")
    .agg(
        pl.len().alias("runs"),
        pl.col("success").mean().alias("success_rate"),
        pl.col("execution_accuracy").mean(),
        pl.col("planning_time_s").mean(),
        pl.col("manipulation_time_s").mean(),
        pl.col("stability_violation_rate").mean(),
    )
    .sort("tier")
)
tier_table"""),
    ("md", None, """\
## Failure modes per tier

Every failure label replay gave (primary and secondary, one row per label in the `failures`
table), counted per tier; the bar chart stacks the labels of each tier."""),
    ("code", "failure-modes", """\
failures = table("failures")
modes = (
    failures.group_by("tier", "label")
    .agg(pl.len().alias("count"))
    .pivot(on="label", index="tier", values="count")
    .fill_null(0)
    .sort("tier")
)
modes"""),
    ("code", "failure-modes-plot", """\
labels = [c for c in modes.columns if c != "tier"]
tiers = [f"tier {t}" for t in modes["tier"]]
fig, ax = plt.subplots(figsize=(7, 4))
bottom = [0] * modes.height
for label in labels:
    counts = modes[label].to_list()
    ax.bar(tiers, counts, bottom=bottom, label=label)
    bottom = [b + c for b, c in zip(bottom, counts)]
ax.set_ylabel("failure labels")
ax.set_title("Failure modes per tier")
if labels:
    ax.legend(fontsize="small")
plt.show()"""),
    ("md", None, """\
## One failed run's timeline

The first failed run (by tier, then run id): each row is a state-machine phase, each bar one
occurrence of it, from the `phases` table (start and end of every phase of every attempt of every
step), in seconds from the run's first phase. Red bars are phases that ended in a failure, orange
ones in a retry."""),
    ("code", "timeline-plot", """\
failed = runs.filter(~pl.col("success")).sort("tier", "run_id")
phases = table("phases")
if failed.height == 0:
    print("every run succeeded: no failed run to show")
else:
    run = failed.row(0, named=True)
    mine = phases.filter(pl.col("run_id") == run["run_id"]).sort("start")
    t0 = mine["start"].min()
    mine = mine.with_columns(((pl.col("start") - t0).dt.total_microseconds() / 1e6).alias("t"))
    names = list(dict.fromkeys(mine["phase"].to_list()))
    colours = {"ok": "tab:blue", "retry": "tab:orange", "failed": "tab:red"}
    fig, ax = plt.subplots(figsize=(9, 0.4 * len(names) + 1.5))
    for y, name in enumerate(names):
        rows = mine.filter(pl.col("phase") == name)
        ax.broken_barh(list(zip(rows["t"], rows["duration_s"])), (y - 0.4, 0.8),
                       facecolors=[colours.get(r, "tab:gray") for r in rows["result"]])
    ax.set_yticks(range(len(names)), names)
    ax.invert_yaxis()
    ax.set_xlabel("seconds from the first phase")
    ax.set_title(f"{Path(run['recording']).name} (tier {run['tier']}, {run['robot']}): "
                 f"failure labels: {run['failures']}")
    plt.show()"""),
]


def build():
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    for kind, tag, source in CELLS:
        cell = new_markdown_cell(source) if kind == "md" else new_code_cell(source)
        if tag:
            cell.metadata["tags"] = [tag]
        nb.cells.append(cell)
    # Stable ids, so a regeneration without changes is byte-identical.
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{i}"
    return nb


if __name__ == "__main__":
    target = Path(__file__).resolve().parent / "analysis.ipynb"
    nbformat.validate(build())
    nbformat.write(build(), str(target))
    print(f"wrote {target}")
