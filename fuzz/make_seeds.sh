#!/usr/bin/env bash
# Rewrites the seed corpora fuzz/corpus/<target>/ from the bundled data with fuzz_make_seeds
# (fuzz/make_seeds.cpp: what each seed is cut from). Needs the fuzz build: bash .ci/fuzz --build-only
# or DEPTHAVOID_FUZZ_BUILD=dir.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEPTHAVOID_FUZZ_BUILD:-$root/build/fuzz}"
cmake --build "$build" --target fuzz_make_seeds --parallel "${DEPTHAVOID_JOBS:-2}"
rm -rf "$root/fuzz/corpus"
ASAN_OPTIONS=detect_leaks=1 "$build/fuzz/fuzz_make_seeds" "$root" "$root/fuzz/corpus"
du -ab "$root/fuzz/corpus" | sort -k2
