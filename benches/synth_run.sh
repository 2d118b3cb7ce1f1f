#!/usr/bin/env bash
# The issue-4 speed target: a 60 s run at 640x480 and 15 Hz (900 RGB-D frames) written in
# under 10 s. Times `duplo-batch synth` end to end (plan, simulation, rendering, CDR, zstd,
# MCAP) on the reference 7-brick structure: once cut at 59.5 s by the time limit (+ the 0.5 s
# tail = exactly 60 s, 900 frames), once complete (71.6 s, 1074 frames). Three runs each;
# prints the median wall time, frames per second and the verdict.
# Usage: benches/synth_run.sh [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/duplo-batch"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for case in "60s --time-limit 59.5" "full"; do
  name=${case%% *}; extra=${case#"$name"}
  times=()
  for _ in $(seq "$runs"); do
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    line=$("$bin" synth --quiet $extra -o "$out/$name.mcap" | head -1)
    end=$(date +%s.%N)
    times+=("$(echo "$end - $start" | bc)")
  done
  median=$(printf '%s\n' "${times[@]}" | sort -n | sed -n "$(( (runs + 1) / 2 ))p")
  frames=$(echo "$line" | sed -E 's/.* ([0-9]+) frames.*/\1/')
  size=$(stat -c %s "$out/$name.mcap")
  verdict=""
  if [ "$name" = 60s ]; then
    if (( $(echo "$median < 10" | bc) )); then verdict="target <10 s: met"; else verdict="target <10 s: missed"; fi
  fi
  printf '%-5s %5s frames  median %6.2f s (runs: %s)  %6.1f frames/s  %6.1f MB  %s\n' \
    "$name" "$frames" "$median" "${times[*]}" "$(echo "$frames / $median" | bc -l)" \
    "$(echo "$size / 1000000" | bc -l)" "$verdict"
done
