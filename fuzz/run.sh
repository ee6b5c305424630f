#!/usr/bin/env bash
# Runs the fuzz targets (docs/fuzzing.md): each for SECONDS from its seeds (fuzz/corpus/<target>/)
# plus what earlier runs of the same build directory found, prints executions and coverage per
# target, then runs every file of the regression corpus (tests/data/bad-inputs/ and
# fuzz/regressions/<target>/) once through the matching targets. Fails on any crash, leak,
# timeout, out-of-memory or non-Error exception.
#
#   fuzz/run.sh [-t SECONDS] [-j JOBS] [-b BUILD_DIR] [TARGET...]
#     -t  seconds per target (default 20; 0: only the regression corpus)
#     -j  targets run at a time (default 2)
#     -b  the fuzz build (default build/fuzz; the binaries are in BUILD_DIR/fuzz/)
#   Work files: BUILD_DIR/fuzz-run/<target>/ (corpus found, log, crash artifacts).
#   Extra libFuzzer flags: DEPTHAVOID_FUZZ_FLAGS (e.g. "-seed=1").
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=20
jobs=2
build="$root/build/fuzz"
while getopts "t:j:b:" opt; do
  case "$opt" in
    t) seconds="$OPTARG" ;;
    j) jobs="$OPTARG" ;;
    b) build="$(cd "$OPTARG" && pwd)" ;;
    *) echo "usage: fuzz/run.sh [-t SECONDS] [-j JOBS] [-b BUILD_DIR] [TARGET...]" >&2; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
all_targets=(pfm kitti_png metric_png dimg middlebury opencv_calib geometry_yaml config chain)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=("${all_targets[@]}"); fi
bin="$build/fuzz"
work="$build/fuzz-run"
for t in "${targets[@]}"; do
  if [ ! -x "$bin/fuzz_$t" ]; then
    echo "error: $bin/fuzz_$t is not built (cmake --build $build --target depthavoid_fuzzers)" >&2
    exit 1
  fi
done

# libFuzzer: 25 s for one input is a hang (an input takes milliseconds; a loaded CI machine stalled
# one for 11 s); 512 MiB in one allocation is more than any input of at most
# 16 KiB may make a reader allocate (a PNG expands 1032-fold at most: 16 MiB); leaks are errors.
common_flags=(-timeout=25 -rss_limit_mb=2048 -malloc_limit_mb=512 -max_len=16384)
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:symbolize=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"

run_one() {
  local t="$1" dir="$work/$1"
  mkdir -p "$dir/corpus" "$dir/artifacts"
  # The first directory receives new inputs; the seeds stay as they are.
  # shellcheck disable=SC2086
  "$bin/fuzz_$t" "${common_flags[@]}" ${DEPTHAVOID_FUZZ_FLAGS:-} -max_total_time="$seconds" -print_final_stats=1 \
    -artifact_prefix="$dir/artifacts/" "$dir/corpus" "$root/fuzz/corpus/$t" > "$dir/log" 2>&1
}

failed=()
if [ "$seconds" -gt 0 ]; then
  echo "fuzz/run.sh: ${#targets[@]} targets, $seconds s each, $jobs at a time"
  pids=()
  names=()
  for t in "${targets[@]}"; do
    run_one "$t" &
    pids+=($!)
    names+=("$t")
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
  done
  for i in "${!pids[@]}"; do
    if ! wait "${pids[$i]}"; then failed+=("${names[$i]}"); fi
  done
  printf '%-14s %12s %9s %7s %8s %8s  %s\n' target executions exec/s cov ft corpus result
  for t in "${targets[@]}"; do
    log="$work/$t/log"
    execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)"
    rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)"
    last="$(grep -E '^#[0-9]+' "$log" | grep -E 'cov: ' | tail -n 1 || true)"
    cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<< "$last")"
    ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<< "$last")"
    corp="$(sed -n 's/.* corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<< "$last")"
    result=ok
    for f in "${failed[@]}"; do if [ "$f" = "$t" ]; then result="FAILED (log: $log)"; fi; done
    printf '%-14s %12s %9s %7s %8s %8s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$result"
  done
  for t in "${failed[@]}"; do
    echo "---- $t: the end of $work/$t/log"
    tail -n 40 "$work/$t/log"
  done
fi

# The regression corpus: each file once through every target that reads its kind.
targets_of() {
  case "$1" in
    pfm-*) echo pfm ;;
    dimg-*) echo dimg ;;
    kitti_png-*) echo kitti_png metric_png ;;
    *.yml | *.yaml | *.txt | *.json | *.xml) echo config geometry_yaml opencv_calib middlebury ;;
  esac
}
regression_failed=0
count=0
for t in "${targets[@]}"; do
  files=()
  for f in "$root"/tests/data/bad-inputs/*; do
    name="$(basename "$f")"
    [ "$name" = README.md ] && continue
    for k in $(targets_of "$name"); do if [ "$k" = "$t" ]; then files+=("$f"); fi; done
  done
  if [ -d "$root/fuzz/regressions/$t" ]; then
    for f in "$root/fuzz/regressions/$t"/*; do
      if [ -f "$f" ] && [ "$(basename "$f")" != README.md ]; then files+=("$f"); fi
    done
  fi
  [ ${#files[@]} -eq 0 ] && continue
  mkdir -p "$work/$t"
  count=$((count + ${#files[@]}))
  if ! "$bin/fuzz_$t" "${common_flags[@]}" "${files[@]}" > "$work/$t/regressions.log" 2>&1; then
    echo "---- regression corpus through fuzz_$t FAILED: the end of $work/$t/regressions.log"
    tail -n 40 "$work/$t/regressions.log"
    regression_failed=1
  fi
done
echo "fuzz/run.sh: regression corpus: $count runs of files through ${#targets[@]} targets$([ "$regression_failed" -eq 0 ] && echo ", all clean")"
if [ ${#failed[@]} -gt 0 ] || [ "$regression_failed" -ne 0 ]; then
  echo "fuzz/run.sh: FAILED: ${failed[*]:-}$([ "$regression_failed" -ne 0 ] && echo " (regression corpus)")" >&2
  exit 1
fi
echo "fuzz/run.sh: all clean"
