#!/usr/bin/env python3
"""Runs `duplo-batch batch` on a Ray cluster: the same batch as a local one, split into N shards.

    ray_batch.py INPUT... -o OUT [--address ADDR] [--tasks N] [--binary PATH] [--jobs J]
                 [--evaluate] [--pipeline FILE] [--set K=V]...

The driver connects to a Ray cluster (`ray.init(address=ADDR)`, default "auto": the cluster that
`ray start` made on this machine, or RAY_ADDRESS) and runs N remote tasks (default: 4 per slot of
the cluster, a slot being J CPUs, at most the number of recordings the inputs name, so that Ray
evens out shards of uneven size). Task i runs, as a subprocess on whichever node Ray places it,

    duplo-batch batch INPUT... -o OUT --shard i/N -q [--jobs J] [--evaluate] [--pipeline FILE] ...

in the driver's working directory. Shards are batch's own deterministic `--shard` (by run id), so
shards 1..N together replay every input once and OUT holds, in content, what a local
`duplo-batch batch INPUT... -o OUT` writes. The binary, the inputs, the pipeline file and OUT must
therefore lie on a filesystem every node sees at the same paths (NFS, a cluster volume).

`--binary` defaults to target/release/duplo-batch of the repository this script lies in (or
$CARGO_TARGET_DIR/release/duplo-batch), else `duplo-batch` on PATH. Each task asks Ray for one
CPU (with `--jobs J`: J CPUs).

At the end the driver prints one combined summary (the sums of the tasks' replayed / already
done / duplicate / failed counts, and every `failed:` line) and exits 1 when any input failed or
any task crashed (a task whose batch did not print its summary: its stderr is shown), else 0.
"""
import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import ray

SUMMARY = re.compile(
    r"^batch: (?P<inputs>\d+) inputs(?: \(shard \S+: (?P<in_shard>\d+)\))?: "
    r"(?P<replayed>\d+) replayed, (?P<done>\d+) already done \(skipped\), "
    r"(?P<duplicate>\d+) duplicate, (?P<failed>\d+) failed in (?P<seconds>[0-9.]+) s"
)
RECORDING_SUFFIXES = (".mcap", ".bag", ".db3")
# Shards by run id are uneven on few inputs (8 recordings in 2 shards came out 6 and 2), so the
# default cuts more shards than the cluster runs at once and lets Ray hand them out as slots free
# up; each extra task only re-identifies the inputs (hashes them: 0.1 s for 8 fixture-sized ones).
SHARDS_PER_SLOT = 4


def parse_args(argv):
    p = argparse.ArgumentParser(
        description="duplo-batch batch on a Ray cluster, one shard per task")
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="recordings, ROS 2 bag folders, folders, globs (as for `batch`)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output folder on a filesystem every node sees")
    p.add_argument("--address", default="auto",
                   help='Ray cluster address (default "auto")')
    p.add_argument("--tasks", type=int, metavar="N",
                   help="shards/tasks (default: 4 x cluster CPUs / J, at most the recordings)")
    p.add_argument("--binary", metavar="PATH",
                   help="duplo-batch binary every node can run (default: this repository's "
                        "target/release/duplo-batch, else duplo-batch on PATH)")
    p.add_argument("--jobs", type=int, default=1, metavar="J",
                   help="--jobs of each task's batch (default 1)")
    p.add_argument("--evaluate", action="store_true",
                   help="score synth recordings against their ground truth")
    p.add_argument("--pipeline", metavar="FILE", help="one pipeline file for every input")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="K=V",
                   help="override one pipeline key (repeatable)")
    args = p.parse_args(argv)
    if args.tasks is not None and args.tasks < 1:
        p.error("--tasks must be at least 1")
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    return args


def default_binary():
    """This repository's release build (in CARGO_TARGET_DIR when set), else `duplo-batch` on
    PATH."""
    repo = Path(__file__).resolve().parent.parent
    built = repo / os.environ.get("CARGO_TARGET_DIR", "target") / "release" / "duplo-batch"
    if built.is_file():
        return str(built)
    found = shutil.which("duplo-batch")
    if found:
        return found
    sys.exit(f"ray_batch.py: no duplo-batch at {built} nor on PATH: build it "
             "(cargo build --release) or pass --binary")


def count_recordings(inputs):
    """About how many recordings the inputs name (only to cap the task count: `batch` itself
    expands the inputs, and an empty shard is harmless)."""
    n = 0
    for given in inputs:
        path = Path(given)
        if path.is_dir():
            if (path / "metadata.yaml").is_file():
                n += 1
            else:
                n += sum(1 for p in path.rglob("*")
                         if p.suffix in RECORDING_SUFFIXES or (p / "metadata.yaml").is_file())
        elif path.exists():
            n += 1
        else:
            n += max(1, len(glob.glob(given, recursive=True)))
    return max(n, 1)


def batch_command(args, binary, shard, tasks):
    cmd = [binary, "batch", *args.inputs, "-o", args.output, "--shard", f"{shard}/{tasks}", "-q",
           "--jobs", str(args.jobs)]
    if args.evaluate:
        cmd.append("--evaluate")
    if args.pipeline:
        cmd += ["--pipeline", args.pipeline]
    for kv in args.sets:
        cmd += ["--set", kv]
    return cmd


@ray.remote
def run_shard(cmd, cwd):
    """One shard's batch as a subprocess; its exit code and output."""
    import socket
    done = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    return {"rc": done.returncode, "stdout": done.stdout, "stderr": done.stderr,
            "node": socket.gethostname()}


def parse_summary(stdout):
    """The counts and the `failed:` lines of one batch's summary, or None when it printed none."""
    counts = None
    failed = []
    for line in stdout.splitlines():
        m = SUMMARY.match(line)
        if m:
            counts = {k: float(v) if k == "seconds" else int(v)
                      for k, v in m.groupdict().items() if v is not None}
        elif line.startswith("failed: "):
            failed.append(line)
    if counts is None:
        return None
    return counts, failed


def collect(refs, shards):
    """Each task's result as it finishes: (shard, result dict or the Ray error)."""
    pending = dict(zip(refs, shards))
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            shard = pending.pop(ref)
            try:
                yield shard, ray.get(ref)
            except ray.exceptions.RayError as err:
                yield shard, err


def main(argv):
    args = parse_args(argv)
    binary = os.path.abspath(args.binary) if args.binary else default_binary()
    started = time.monotonic()
    ray.init(address=args.address, log_to_driver=False)
    cpus = int(ray.cluster_resources().get("CPU", 1))
    slots = max(1, cpus // args.jobs)
    tasks = args.tasks or min(SHARDS_PER_SLOT * slots, count_recordings(args.inputs))
    cwd = os.getcwd()
    task = run_shard.options(num_cpus=args.jobs)
    shards = list(range(1, tasks + 1))
    refs = [task.remote(batch_command(args, binary, i, tasks), cwd) for i in shards]

    totals = {"replayed": 0, "done": 0, "duplicate": 0, "failed": 0}
    inputs = 0
    failed_lines = []
    shard_lines = []
    crashed = []
    for shard, result in sorted(collect(refs, shards), key=lambda r: r[0]):
        if isinstance(result, Exception):
            crashed.append(f"task {shard}/{tasks} crashed: {str(result).splitlines()[0]}")
            continue
        parsed = parse_summary(result["stdout"])
        if parsed is None or result["rc"] not in (0, 1):
            tail = result["stderr"].strip().splitlines()[-1:] or ["(no output)"]
            crashed.append(f"task {shard}/{tasks} on {result['node']} exited {result['rc']}: "
                           f"{tail[0]}")
            continue
        counts, failed = parsed
        shard_lines.append(f"  task {shard}/{tasks} on {result['node']}: "
                           f"{counts.get('in_shard', counts['inputs'])} of {counts['inputs']} "
                           f"inputs in {counts['seconds']:.1f} s")
        inputs = counts["inputs"]
        for key in totals:
            totals[key] += counts[key]
        failed_lines += failed
    seconds = time.monotonic() - started
    print(f"ray batch: {inputs} inputs in {tasks} tasks: {totals['replayed']} replayed, "
          f"{totals['done']} already done (skipped), {totals['duplicate']} duplicate, "
          f"{totals['failed']} failed in {seconds:.1f} s -> {args.output}")
    for line in shard_lines + failed_lines + crashed:
        print(line)
    ray.shutdown()
    return 1 if totals["failed"] or crashed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
