#!/usr/bin/env bash
# Our ICP against Open3D's on the same inputs (issue 9, "Side by side with a peer"): a 640x480
# tier-4 synth recording (generated when missing), each detection on N of its frames matched
# to the truth with what ICP was given (the region's points, the start pose from the top face
# and the box) and what ours gave (examples/perception_peer_dump.rs, release), then Open3D's
# point-to-plane registration_icp on the same points, start and model points with normals
# (benches/perception_open3d.py), once on one OpenMP thread (ours is timed on one thread) and
# once with Open3D's default threads. Prints the tables.
#
# Open3D (`open3d` and `numpy` from PyPI, about 400 MB; the wheel also needs the system's
# libusb-1.0) lives in its own venv, made here and used by nothing else: the test command never
# needs it.
#
# Env: DUPLO_OPEN3D_VENV (default /tmp/duplo-open3d-venv), DUPLO_BENCH_DIR (recording,
# default /tmp/duplo-bench), DUPLO_PEER_FRAMES (default 30), CARGO_TARGET_DIR (as cargo).
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${DUPLO_OPEN3D_VENV:-/tmp/duplo-open3d-venv}
dir=${DUPLO_BENCH_DIR:-/tmp/duplo-bench}
frames=${DUPLO_PEER_FRAMES:-30}
target=${CARGO_TARGET_DIR:-$PWD/target}

if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import open3d' 2>/dev/null; then
  echo "== installing open3d and numpy into $venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet open3d numpy
fi
if ! err=$("$venv/bin/python" -c 'import open3d' 2>&1); then
  echo "$venv: open3d does not import: ${err##*$'\n'}" >&2
  echo "  (its wheel needs libusb-1.0 from the system: on Debian, apt-get install libusb-1.0-0)" >&2
  exit 2
fi

cargo build --release --locked --quiet --bin duplo-batch --example perception_peer_dump
mkdir -p "$dir"
rec="$dir/perception-t4-ur5.mcap"
if [ ! -s "$rec" ]; then
  echo "== generating $rec"
  "$target/release/duplo-batch" synth --quiet --spec datasets/structures/tier4/task_002.yaml \
    --tier 4 --robot ur5 --seed 1 --rate 3.75 -o "$rec" | head -1
fi
dump="$dir/perception-peer-dump.json"
"$target/release/examples/perception_peer_dump" "$rec" --frames "$frames" -o "$dump"
echo "== Open3D on one thread"
OMP_NUM_THREADS=1 "$venv/bin/python" benches/perception_open3d.py "$dump"
echo "== Open3D with its default threads"
"$venv/bin/python" benches/perception_open3d.py "$dump"
