# Shared helpers of the .ci scripts; sourced, not run. Run from anywhere: paths are absolute.
# DEPTHAVOID_JOBS (default 2) sets the build parallelism.

DEPTHAVOID_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEPTHAVOID_JOBS="${DEPTHAVOID_JOBS:-2}"

section() {
  printf '\n==== %s ====\n' "$*"
}

# build_dir CONFIG: where a named configuration is built (release | sanitize).
build_dir() {
  printf '%s/build/%s' "$DEPTHAVOID_ROOT" "$1"
}

# configure_and_build CONFIG [TARGET...]: configures and builds one of the two
# configurations .ci/run checks; with targets, builds only those.
#   release   Release, warnings as errors, everything (tests, benchmarks, examples, the Python
#             module and its pytest suite)
#   sanitize  -fsanitize=address,undefined,float-cast-overflow (GCC's undefined leaves the
#             float-to-int overflow check out), warnings as errors, no benchmarks; a Debug build
#             (assertions on) at -O1 -g1: twice as fast to compile as -O2 -g, still fast to run,
#             and the line tables are enough for file:line in the sanitizers' stack traces
configure_and_build() {
  local config="$1"
  shift
  local dir
  dir="$(build_dir "$config")"
  local options=(-DDEPTHAVOID_WARNINGS_AS_ERRORS=ON)
  case "$config" in
    release) options+=(-DCMAKE_BUILD_TYPE=Release -DDEPTHAVOID_BUILD_PYTHON=ON) ;;
    sanitize)
      options+=(-DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1"
                "-DDEPTHAVOID_SANITIZE=address,undefined,float-cast-overflow" -DDEPTHAVOID_BUILD_BENCHMARKS=OFF) ;;
    *) echo "error: unknown configuration '$config' (release | sanitize)" >&2; return 1 ;;
  esac
  section "configure $config: $dir"
  cmake -S "$DEPTHAVOID_ROOT" -B "$dir" "${options[@]}"
  section "build $config${*:+: $*}"
  local targets=()
  for target in "$@"; do targets+=(--target "$target"); done
  cmake --build "$dir" --parallel "$DEPTHAVOID_JOBS" "${targets[@]}"
}
