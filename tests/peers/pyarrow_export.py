"""Compare, field by field, the Parquet tables of `duplo-batch export` (read with pyarrow) with
what Python `rosbags` decodes from the same recording, for the Rust peer test tests/export.rs.

Usage: pyarrow_export.py DIR RECORDING. Every `*.parquet` in DIR is one topic table (its topic
in the key-value metadata `duplo.topic`). For each, the recording's messages on that topic (in
rosbags' log-time order) must match the table's rows one to one: `log_time` (as int64 ns) is
rosbags' timestamp, and every message field equals its column value (nested messages as
structs, arrays as lists, byte arrays as binary, ROS 1 times as {sec, nanosec}; floats
exactly, NaN equal to NaN). Message types without fields are not columns (Parquet has no empty
group), so such rosbags fields are only checked to be empty.

Prints one JSON object: {"tables", "rows", "values" (leaf values compared), "topics" ({topic:
rows}), "mismatches" (the first 30, as "topic row N path: ours X, rosbags Y"), "mismatch_count",
"schema_version" ({topic: duplo.schema_version}), "run_ids" (the distinct run_id values)}.
"""

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

DUMMY = 'structure_needs_at_least_one_member'
MAX_SHOWN = 30


class Checker:
    def __init__(self, typestore):
        self.ts = typestore
        self.values = 0
        self.mismatches = []
        self.mismatch_count = 0

    def fail(self, where, ours, theirs):
        self.mismatch_count += 1
        if len(self.mismatches) < MAX_SHOWN:
            self.mismatches.append(f'{where}: ours {ours!r:.120}, rosbags {theirs!r:.120}')

    def fields(self, value):
        _, fields = self.ts.fielddefs[value.__msgtype__]
        return [name for name, _ in fields if name != DUMMY]

    def is_empty(self, value):
        if dataclasses.is_dataclass(value):
            return all(self.is_empty(getattr(value, n)) for n in self.fields(value))
        return False

    def compare(self, ours, theirs, where):
        if dataclasses.is_dataclass(theirs):
            self.compare_struct(ours, theirs, where)
        elif isinstance(ours, bytes):
            raw = np.asarray(theirs).astype(np.uint8).tobytes()
            self.values += 1
            if ours != raw:
                self.fail(where, f'{len(ours)} bytes', f'{len(raw)} bytes')
        elif isinstance(theirs, (np.ndarray, list, tuple)):
            theirs = list(theirs)
            if not isinstance(ours, list) or len(ours) != len(theirs):
                self.fail(where, ours, theirs)
                return
            for i, (o, t) in enumerate(zip(ours, theirs)):
                self.compare(o, t, f'{where}[{i}]')
        else:
            self.compare_leaf(ours, theirs, where)

    def compare_struct(self, ours, theirs, where):
        names = [n for n in self.fields(theirs) if not self.is_empty(getattr(theirs, n))]
        if not isinstance(ours, dict) or sorted(ours) != sorted(names):
            self.fail(where, sorted(ours) if isinstance(ours, dict) else ours, names)
            return
        for name in names:
            self.compare(ours[name], getattr(theirs, name), f'{where}.{name}')

    def compare_leaf(self, ours, theirs, where):
        self.values += 1
        if isinstance(theirs, np.generic):
            theirs = theirs.item()
        if isinstance(theirs, float) and isinstance(ours, float):
            if ours == theirs or (math.isnan(ours) and math.isnan(theirs)):
                return
        elif type(ours) is type(theirs) and ours == theirs:
            return
        elif isinstance(ours, int) and isinstance(theirs, int) and not isinstance(ours, bool):
            # rosbags reads ROS 2 `byte` as int8, ROS 2 (and we) as an octet.
            if ours == theirs or ours == theirs + 256:
                return
        self.fail(where, ours, theirs)


def open_reader(recording):
    if recording.suffix == '.bag':
        return AnyReader([recording])
    return AnyReader([recording], default_typestore=get_typestore(Stores.LATEST))


def check(out_dir, recording):
    summary = {'tables': 0, 'rows': 0, 'topics': {}, 'schema_version': {}, 'run_ids': []}
    run_ids = set()
    with open_reader(recording) as reader:
        checker = Checker(reader.typestore)
        for path in sorted(out_dir.glob('*.parquet')):
            table = pq.read_table(path)
            meta = {k.decode(): v.decode() for k, v in (table.schema.metadata or {}).items()}
            topic = meta['duplo.topic']
            summary['schema_version'][topic] = meta.get('duplo.schema_version')
            conns = [c for c in reader.connections if c.topic == topic]
            theirs = list(reader.messages(connections=conns))
            log_times = table.column('log_time').cast('int64').to_pylist()
            rows = table.drop_columns(['log_time', 'publish_time', 'run_id']).to_pylist()
            run_ids.update(table.column('run_id').to_pylist())
            summary['tables'] += 1
            summary['rows'] += len(rows)
            summary['topics'][topic] = len(rows)
            if len(rows) != len(theirs):
                checker.fail(topic, f'{len(rows)} rows', f'{len(theirs)} messages')
                continue
            for i, (row, t, (conn, stamp, raw)) in enumerate(zip(rows, log_times, theirs)):
                where = f'{topic} row {i}'
                checker.values += 1
                if t != stamp:
                    checker.fail(f'{where} log_time', t, stamp)
                msg = reader.deserialize(raw, conn.msgtype)
                checker.compare(row, msg, where)
    summary['values'] = checker.values
    summary['mismatches'] = checker.mismatches
    summary['mismatch_count'] = checker.mismatch_count
    summary['run_ids'] = sorted(run_ids)
    return summary


def main():
    out_dir, recording = Path(sys.argv[1]), Path(sys.argv[2])
    json.dump(check(out_dir, recording), sys.stdout)


if __name__ == '__main__':
    main()
