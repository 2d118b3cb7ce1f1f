"""A batch's output folder as three peers read it: each table's folder as one hive-partitioned
dataset through pyarrow, polars and DuckDB (rows, columns, distinct robot/tier/run ids), and the
manifest's rows. Prints JSON."""
import json
import sys
from pathlib import Path

import duckdb
import polars as pl
import pyarrow.dataset as ds

out = Path(sys.argv[1])
tables = sys.argv[2].split(",")


def summary(columns, rows, robots, tiers, run_ids):
    return {
        "columns": sorted(columns),
        "rows": rows,
        "robots": sorted(r for r in set(robots) if r is not None),
        "tiers": sorted(str(t) for t in set(tiers) if t is not None),
        "run_ids": sorted(set(run_ids)),
    }


result = {}
for name in tables:
    folder = out / name
    t = ds.dataset(folder, format="parquet", partitioning="hive").to_table()
    d = t.to_pydict()
    via_pyarrow = summary(t.column_names, t.num_rows, d["robot"], d["tier"], d["run_id"])
    p = pl.scan_parquet(str(folder / "**" / "*.parquet"), hive_partitioning=True).collect()
    via_polars = summary(p.columns, p.height, p["robot"].to_list(), p["tier"].to_list(), p["run_id"].to_list())
    con = duckdb.connect()
    q = con.sql(f"select * from read_parquet('{folder}/**/*.parquet', hive_partitioning=true)")
    rows = q.fetchall()
    cols = q.columns
    col = lambda c: [r[cols.index(c)] for r in rows]
    via_duckdb = summary(cols, len(rows), col("robot"), col("tier"), col("run_id"))
    result[name] = {"pyarrow": via_pyarrow, "polars": via_polars, "duckdb": via_duckdb}

import pyarrow as pa
m = ds.dataset(out / "manifest", format="parquet").to_table()
m = m.set_column(m.schema.get_field_index("finished_at"), "finished_at", m["finished_at"].cast(pa.int64()))
manifest = m.to_pylist()
result["manifest"] = sorted(manifest, key=lambda m: m["input"])
print(json.dumps(result))
