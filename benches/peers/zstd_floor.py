"""The floor under any single-threaded reader of an MCAP file with zstd chunks: decompress
every chunk once with libzstd (the Python `zstandard` binding, as the `mcap` package does) and
nothing else. Prints one JSON object: chunks, compressed and uncompressed bytes, seconds, CPU
seconds.

Usage: python zstd_floor.py FILE.mcap
"""

import json
import sys
import time

import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.data_stream import ReadDataStream


def main():
    path = sys.argv[1]
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
        chunks = []
        for ci in summary.chunk_indexes:
            f.seek(ci.chunk_start_offset + 1 + 8)  # opcode, record length
            chunks.append(Chunk.read(ReadDataStream(f)))
    t0, c0 = time.perf_counter(), time.process_time()
    out = 0
    for ch in chunks:
        assert ch.compression == "zstd", ch.compression
        out += len(zstandard.decompress(ch.data, ch.uncompressed_size))
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(json.dumps({
        "chunks": len(chunks), "compressed_bytes": sum(len(c.data) for c in chunks),
        "uncompressed_bytes": out, "seconds": round(seconds, 3), "cpu_s": round(cpu, 3),
    }))


if __name__ == "__main__":
    main()
