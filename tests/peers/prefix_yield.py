"""How many bytes a streaming decompressor yields from prefixes of a compressed stream, for the
Rust peer test tests/truncation.rs (a recording cut inside a chunk keeps the messages of the
chunk's bytes that still decompress).

Usage: prefix_yield.py COMPRESSION FILE CUT... COMPRESSION is zstd, lz4 (frame format) or bz2;
FILE holds the whole compressed stream; each CUT is a prefix length in bytes. For each cut, the
stream's first CUT bytes are fed to Python's own streaming decompressor (zstandard's
decompressobj, lz4.frame's LZ4FrameDecompressor, the standard library's BZ2Decompressor) and
the bytes it hands out are counted.

Prints one JSON list: the bytes yielded per cut, in the order given.
"""

import bz2
import json
import sys

import lz4.frame
import zstandard


def decompressor(compression):
    if compression == 'zstd':
        return zstandard.ZstdDecompressor().decompressobj()
    if compression == 'lz4':
        return lz4.frame.LZ4FrameDecompressor()
    if compression == 'bz2':
        return bz2.BZ2Decompressor()
    raise SystemExit(f'unknown compression {compression!r}')


def main():
    compression, path, *cuts = sys.argv[1:]
    data = open(path, 'rb').read()
    out = []
    for cut in map(int, cuts):
        out.append(len(decompressor(compression).decompress(data[:cut])))
    print(json.dumps(out))


if __name__ == '__main__':
    main()
