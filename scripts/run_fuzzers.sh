#!/usr/bin/env bash
# Long fuzzing runs (issue 20): builds the fuzz preset and runs each target for RUNS executions (default 1e7) or
# SECONDS seconds, whichever comes first, one target at a time, with its seeds, reproducers and dictionary. New
# inputs go to build/fuzz/fuzz/corpus/<target>, findings to build/fuzz/fuzz/artifacts/; the last lines of each log
# (build/fuzz/fuzz/long_<target>.log) give the executions done.
#   scripts/run_fuzzers.sh [target ...]      RUNS=10000000 SECONDS_PER_TARGET=36000 JOBS=1
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
RUNS="${RUNS:-10000000}"
SECONDS_PER_TARGET="${SECONDS_PER_TARGET:-36000}"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  # Fastest first (docs/fuzzing.md gives the rates measured).
  targets=(endpoint gait_commands timeline yarp_log mxtp trajectory mvnx qps bvh yaml urdf)
fi
out=build/fuzz/fuzz
for t in "${targets[@]}"; do
  mkdir -p "$out/corpus/$t" "$out/artifacts"
  args=(-runs="$RUNS" -max_total_time="$SECONDS_PER_TARGET" -timeout=1 -rss_limit_mb=2048 -print_final_stats=1
        -artifact_prefix="$out/artifacts/$t-")
  case "$t" in mxtp) args+=(-max_len=4096) ;; endpoint) args+=(-max_len=256) ;; *) args+=(-max_len=16384) ;; esac
  [ -f "fuzz/dict/$t.dict" ] && args+=(-dict="fuzz/dict/$t.dict")
  inputs=("fuzz/corpus/$t")
  [ -d "fuzz/regressions/$t" ] && inputs+=("fuzz/regressions/$t")
  echo "run_fuzzers: $t"
  TMPDIR="$out" nice -n 15 "$out/fuzz_$t" "${args[@]}" "$out/corpus/$t" "${inputs[@]}" >"$out/long_$t.log" 2>&1 || {
    echo "run_fuzzers: $t found something: see $out/long_$t.log and $out/artifacts/"; exit 1; }
  grep -E "^stat::number_of_executed_units|^Done" "$out/long_$t.log"
done
