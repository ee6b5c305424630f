#!/usr/bin/env bash
# Runs every benchmark binary once, one after the other, and writes their JSON, the load before
# and after each, and a description of the machine to OUT (docs/performance.md, "Build and run").
#
#   benchmarks/run_all.sh BUILD_DIR OUT [REPETITIONS]
#
# BUILD_DIR is a Release build with the benchmarks (e.g. build/release); REPETITIONS defaults to
# 5 (3 for bench_corridor and bench_avoider, the long ones). Then: python3 benchmarks/perf_tables.py OUT
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 BUILD_DIR OUT [REPETITIONS]" >&2
  exit 2
fi
build="$1"
out="$2"
reps="${3:-5}"
long_reps=$(( reps < 3 ? reps : 3 ))
mkdir -p "$out"
{
  date -u '+date: %Y-%m-%d %H:%M:%S UTC'
  echo "commit: $(git -C "$(dirname "$0")/.." rev-parse --short HEAD 2>/dev/null || echo unknown)"
  lscpu | grep -E 'Model name|^CPU\(s\)|Thread|MHz|L1d|L2|L3' || true
  c++ --version | head -n 1
} > "$out/machine.txt"
: > "$out/load.txt"
for b in bench_speck_filter bench_sky_detector bench_pyramid bench_tracker bench_corridor bench_avoider bench_pipeline; do
  exe="$build/benchmarks/$b"
  if [ ! -x "$exe" ]; then
    echo "error: $exe is not built" >&2
    exit 1
  fi
  r=$reps
  case "$b" in bench_corridor | bench_avoider) r=$long_reps ;; esac
  echo "$b start $(date -u +%H:%M:%S) $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/load.txt"
  "$exe" --benchmark_repetitions="$r" --benchmark_report_aggregates_only=true \
    --benchmark_out="$out/$b.json" --benchmark_out_format=json > "$out/$b.txt" 2>&1
  echo "$b end   $(date -u +%H:%M:%S) $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/load.txt"
done
