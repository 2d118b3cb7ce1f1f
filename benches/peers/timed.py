"""Runs one reader of the ingest benchmark and prints its JSON line with the process's wall
time (`wall_s`) and CPU time (`cpu_s`, user + system, from the child's rusage) added, and
`file_bytes` for FILE. With --devnull the command's output is discarded (for `cat FILE`) and
`seconds` is the wall time; otherwise the command prints one JSON object (read_all.rs and the
Python peers do), whose `seconds` (open + read, measured inside) is kept.

Usage: python timed.py [--devnull] FILE -- CMD...
"""

import json
import os
import resource
import subprocess
import sys
import time


def main():
    args = sys.argv[1:]
    devnull = args[0] == "--devnull"
    if devnull:
        args = args[1:]
    path, sep, cmd = args[0], args[1], args[2:]
    assert sep == "--", __doc__
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL if devnull else subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    result = {"seconds": wall} if devnull else json.loads(out.stdout.strip().splitlines()[-1])
    result.update({"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "file_bytes": os.path.getsize(path)})
    print(json.dumps(result))


if __name__ == "__main__":
    main()
