#!/usr/bin/env bash
# Ingest speed against the Python peers (issue 3, "Speed"): read and decode every message of
# the generated ~1 GB recording (zstd chunks, and the same uncompressed) with ours
# (examples/read_all.rs, release), Python `rosbags` (benches/peers/read_rosbags.py) and Python
# `mcap` + `mcap-ros2-support` (benches/peers/read_mcap.py), next to `cat FILE > /dev/null`;
# prints a table with the ratios and the targets.
#
# Ours decompresses chunks on the rayon pool (one thread per core), reading with the borrowing
# Messages::next_ref; the rows marked "owned" and "one core" are for information.
#
# Env: DUPLO_BENCH_DIR (recordings, default /tmp/duplo-bench; generated when missing by
# examples/make_bench_recording.rs), DUPLO_PYTHON (default .venv/bin/python, which
# ./scripts/test creates), DUPLO_BENCH_SECONDS (recording length, default 22 s ≈ 1 GB),
# CARGO_TARGET_DIR (as cargo). Page cache warm: every file is read once before timing; ours and
# cat best of 3, each Python peer one run (they take minutes).
set -euo pipefail
cd "$(dirname "$0")/.."

dir=${DUPLO_BENCH_DIR:-/tmp/duplo-bench}
py=${DUPLO_PYTHON:-$PWD/.venv/bin/python}
target=${CARGO_TARGET_DIR:-$PWD/target}
if [ ! -x "$py" ]; then
  echo "no Python at $py: run ./scripts/test once (it creates .venv), or" >&2
  echo "  python3 -m venv .venv && .venv/bin/pip install -r tests/requirements.txt" >&2
  exit 2
fi

cargo build --release --locked --quiet --example make_bench_recording --example read_all
ours="$target/release/examples/read_all"
zstd="$dir/bench-zstd.mcap"
none="$dir/bench-none.mcap"
if [ ! -s "$zstd" ] || [ ! -s "$none" ]; then
  echo "== generating $zstd and $none"
  "$target/release/examples/make_bench_recording" "$dir" --seconds "${DUPLO_BENCH_SECONDS:-22}"
fi

results=$(mktemp)
trap 'rm -f "$results"' EXIT
timed() { "$py" benches/peers/timed.py "$@"; }
# best_of N LABEL FILE [--devnull] CMD...: runs CMD N times (through timed.py), keeps the run
# with the fewest seconds.
best_of() {
  local n=$1 label=$2 file=$3; shift 3
  local best="" line quiet=()
  if [ "$1" = --devnull ]; then quiet=(--devnull); shift; fi
  for _ in $(seq "$n"); do
    line=$(timed "${quiet[@]}" "$file" -- "$@")
    best=$(printf '%s\n%s\n' "$best" "$line" | "$py" -c '
import json, sys
runs = [json.loads(l) for l in sys.stdin if l.strip()]
print(json.dumps(min(runs, key=lambda r: r["seconds"])))')
  done
  "$py" -c 'import json, sys; r = json.loads(sys.argv[3]); r["label"] = sys.argv[1]; r["file"] = sys.argv[2]; print(json.dumps(r))' \
    "$label" "$(basename "$file")" "$best" >> "$results"
}

echo "== warming the page cache"
cat "$zstd" "$none" > /dev/null
uptime

for f in "$zstd" "$none"; do
  echo "== $(basename "$f")"
  best_of 3 cat "$f" --devnull cat "$f"
  best_of 3 "ours (typed)" "$f" "$ours" "$f"
  best_of 3 "ours (dynamic)" "$f" "$ours" "$f" --dynamic
  best_of 3 "ours (/joint_states only, typed)" "$f" "$ours" "$f" --topic /joint_states
  # The API that copies (Iterator of RawMessage, owned Image), and the borrowed path on one
  # pool thread pinned with the reader to one core: for information, not for the verdicts.
  best_of 3 "ours (typed, owned RawMessage + Image)" "$f" "$ours" "$f" --owned
  best_of 3 "ours (typed), one core (RAYON_NUM_THREADS=1 taskset -c 0)" "$f" \
    env RAYON_NUM_THREADS=1 taskset -c 0 "$ours" "$f"
done
# Not for the verdicts: how much of ours is glibc malloc giving each ~1 MB image buffer back to
# the kernel and faulting it in again (a larger trim threshold keeps freed pages).
best_of 3 "ours (typed), MALLOC_TRIM_THRESHOLD_=256MiB" "$none" \
  env MALLOC_TRIM_THRESHOLD_=268435456 MALLOC_MMAP_THRESHOLD_=33554432 "$ours" "$none"
echo "== zstd decompression alone (libzstd through Python zstandard, best of 3)"
floor=$(for _ in 1 2 3; do "$py" benches/peers/zstd_floor.py "$zstd"; done | "$py" -c '
import json, sys
print(json.dumps(min((json.loads(l) for l in sys.stdin), key=lambda r: r["cpu_s"])))')
echo "$floor"
echo "== rosbags (one run)"
best_of 1 rosbags "$zstd" "$py" benches/peers/read_rosbags.py "$zstd"
echo "== mcap + mcap-ros2-support (one run)"
best_of 1 "mcap python" "$zstd" "$py" benches/peers/read_mcap.py "$zstd"
uptime

"$py" - "$results" "$floor" <<'PY'
import json, sys

runs = [json.loads(l) for l in open(sys.argv[1])]
floor = json.loads(sys.argv[2])
by = {(r["file"], r["label"]): r for r in runs}
print()
print("seconds: open + read + decode, measured inside each reader (cat: process wall time); "
      "CPU: user + system of the whole process")
print()
print("| reader | file | messages | seconds | MB/s (file) | messages/s | CPU s |")
print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
for r in runs:
    s = r["seconds"]
    msgs = r.get("messages")
    print(f"| {r['label']} | {r['file']} | {msgs if msgs is not None else '-'} | {s:.3f} | "
          f"{r['file_bytes'] / 1e6 / s:.1f} | {f'{msgs / s:,.0f}' if msgs else '-'} | {r['cpu_s']:.2f} |")

counts = {r["messages"] for r in runs if "messages" in r and "only" not in r["label"]}
if len(counts) != 1:
    sys.exit(f"the readers disagree on the message count: {sorted(counts)}")

def ratio(slow, fast, key):
    return by[slow][key] / by[fast][key]
Z, N = "bench-zstd.mcap", "bench-none.mcap"
rows = [
    ("zstd: ours >= 10x rosbags", (Z, "rosbags"), (Z, "ours (typed)"), (Z, "ours (dynamic)"), 10),
    ("zstd: ours >= 5x mcap Python", (Z, "mcap python"), (Z, "ours (typed)"), (Z, "ours (dynamic)"), 5),
    ("uncompressed: ours >= 0.5x cat throughput", (N, "cat"), (N, "ours (typed)"), (N, "ours (dynamic)"), 0.5),
]
print()
print("| target | ours typed, wall | ours typed, CPU | ours dynamic, wall | verdict (wall) |")
print("| --- | ---: | ---: | ---: | --- |")
for name, slow, typed, dyn, want in rows:
    w = ratio(slow, typed, "seconds")
    c = ratio(slow, typed, "cpu_s")
    d = ratio(slow, dyn, "seconds")
    print(f"| {name} | {w:.2f}x | {c:.2f}x | {d:.2f}x | {'met' if w >= want else 'NOT met'} |")
print()
print(f"zstd decompression alone of the {floor['chunks']} chunks takes {floor['cpu_s']:.2f} CPU s on one "
      "thread, so a one-thread reader doing nothing else is at most "
      f"{by[(Z, 'rosbags')]['cpu_s'] / floor['cpu_s']:.1f}x rosbags and "
      f"{by[(Z, 'mcap python')]['cpu_s'] / floor['cpu_s']:.1f}x mcap Python in CPU time")
import os
cores = os.cpu_count()
wall_floor = floor["cpu_s"] / cores
print(f"on {cores} cores, perfectly parallel decompression alone takes at least {wall_floor:.3f} s wall: "
      f"at most {by[(Z, 'rosbags')]['seconds'] / wall_floor:.1f}x rosbags and "
      f"{by[(Z, 'mcap python')]['seconds'] / wall_floor:.1f}x mcap Python (wall, this run's peers); "
      f"10x rosbags needs <= {by[(Z, 'rosbags')]['seconds'] / 10:.3f} s, 5x mcap Python <= {by[(Z, 'mcap python')]['seconds'] / 5:.3f} s")
PY
