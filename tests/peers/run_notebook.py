"""Executes notebooks/analysis.ipynb with nbclient against a batch OUT and prints, as JSON, what
its checked cells produced: the tier table cell's text output and the tiers found in it, and the
output types of the figure cells.

    run_notebook.py NOTEBOOK OUT

Exits 1 (with the reason on stderr) when the notebook raises, the tier table lacks a tier the runs
table has, or a figure cell produced no image/png."""
import json
import os
import re
import sys

import nbformat
import polars as pl
from nbclient import NotebookClient

notebook, out = sys.argv[1], sys.argv[2]
os.environ["DUPLO_BATCH_OUT"] = out
nb = nbformat.read(notebook, as_version=4)
NotebookClient(nb, timeout=120, kernel_name="python3",
               resources={"metadata": {"path": os.path.dirname(notebook)}}).execute()


def tagged(tag):
    cells = [c for c in nb.cells if tag in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        sys.exit(f"{notebook}: {len(cells)} cells tagged {tag}, expected 1")
    return cells[0]


def text_of(cell):
    texts = []
    for o in cell.get("outputs", []):
        if o.get("output_type") in ("execute_result", "display_data"):
            texts.append(o.get("data", {}).get("text/plain", ""))
        elif o.get("output_type") == "stream":
            texts.append(o.get("text", ""))
    return "\n".join(texts)


def output_types(cell):
    return sorted({mime for o in cell.get("outputs", []) for mime in o.get("data", {})})


table_text = text_of(tagged("tier-table"))
# polars prints string cells quoted: the tier column's values are "1", "2", ...
tiers_shown = sorted(set(re.findall(r'^│ "?(\d+)"?\s+┆', table_text, flags=re.M)))
runs_tiers = sorted(pl.scan_parquet(f"{out}/runs/**/*.parquet", hive_partitioning=True)
                    .select(pl.col("tier").cast(pl.Utf8)).unique().collect()["tier"].to_list())
result = {
    "tier_table": table_text,
    "tiers_shown": tiers_shown,
    "runs_tiers": runs_tiers,
    "figures": {tag: output_types(tagged(tag)) for tag in ("failure-modes-plot", "timeline-plot")},
    "errors": [o.get("ename") for c in nb.cells for o in c.get("outputs", [])
               if o.get("output_type") == "error"],
}
print(json.dumps(result))
problems = []
if tiers_shown != runs_tiers:
    problems.append(f"tier table shows tiers {tiers_shown}, the runs have {runs_tiers}")
for tag, types in result["figures"].items():
    if "image/png" not in types:
        problems.append(f"cell {tag} produced {types}, no image/png")
if problems:
    sys.exit("; ".join(problems))
