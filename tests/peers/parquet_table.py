"""What a notebook sees of one of our Parquet tables, read with pyarrow: the table, its
columns (name, Arrow type, nullable), rows, distinct run ids and the duplo.* file metadata.
Imported by the peers that read a stage's tables."""
import pyarrow.parquet as pq


def describe(path):
    t = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (pq.read_metadata(path).metadata or {}).items()
            if k.decode().startswith("duplo.")}
    d = t.to_pydict()
    return t, d, {
        "columns": [[f.name, str(f.type), f.nullable] for f in t.schema],
        "rows": t.num_rows,
        "run_ids": sorted(set(d["run_id"])),
        "meta": meta,
    }
