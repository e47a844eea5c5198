#!/usr/bin/env bash
# Fuzzes every reader a user hands a file to (tests/fuzz: TOD pbtxt, configs, the board, clicks,
# checkpoints, CAD files, the tuning cache, images) with libFuzzer under ASan + UBSan, SECONDS
# each (default 60), and prints executions, corpus size and findings per target.
#   scripts/fuzz.sh [SECONDS] [TARGET...]
# Each target starts from its seeds (tests/fuzz/seeds/), the kept regression inputs
# (tests/fuzz/regressions/) and what earlier runs here found (build-asan/fuzz/corpus/). A crash,
# leak, hang (10 s), allocation over 1 GiB or an exception other than kp::Error is a finding: its
# input lands in build-asan/fuzz/findings/TARGET/ and the script exits 1. Fix the reader, then
# keep the input in tests/fuzz/regressions/TARGET/ (the fuzz.TARGET test runs it from then on).
# KEYPOSE_FUZZ_SEED=N fixes libFuzzer's seed (0, the default: a new one each run) and
# KEYPOSE_FUZZ_RUNS=N stops after N inputs, so that CI's short pass repeats the same inputs
# whatever the machine's speed; finding new bugs is what the long runs here are for.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
# The fuzz targets of the checked build (configured by an earlier checked run, or now).
if [ -f build-asan/CMakeCache.txt ]; then
  cmake --build build-asan -j"$(nproc)" --target fuzz_targets >/dev/null
else
  scripts/setup.sh --sanitize-subset >/dev/null
fi
root=$PWD
bin=build-asan/tests/fuzz
work=build-asan/fuzz
mkdir -p "$work/tmp"
export TMPDIR="$root/$work/tmp"  # the targets' scratch files
targets=("$@")
if ((${#targets[@]} == 0)); then
  for exe in "$bin"/fuzz_*; do targets+=("$(basename "$exe" | sed 's/^fuzz_//')"); done
fi
printf '%-18s %12s %10s %8s %9s\n' target executions exec/s corpus findings
failed=0
for t in "${targets[@]}"; do
  exe="$bin/fuzz_$t"
  [ -x "$exe" ] || { echo "fuzz: no target $t (built: $(ls "$bin" | grep '^fuzz_' | tr '\n' ' '))"; exit 2; }
  mkdir -p "$work/corpus/$t" "$work/findings/$t" tests/fuzz/regressions/"$t"
  log="$work/$t.log"
  rc=0
  "$exe" -max_total_time="$seconds" -seed="${KEYPOSE_FUZZ_SEED:-0}" -runs="${KEYPOSE_FUZZ_RUNS:--1}" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -print_final_stats=1 \
    -artifact_prefix="$work/findings/$t/" "$work/corpus/$t" "tests/fuzz/seeds/$t" "tests/fuzz/regressions/$t" \
    >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  corpus=$(find "$work/corpus/$t" -type f | wc -l)
  findings=$(find "$work/findings/$t" -type f | wc -l)
  printf '%-18s %12s %10s %8s %9s\n' "$t" "${execs:-?}" "${rate:-?}" "$corpus" "$findings"
  if [ "$rc" -ne 0 ] || [ "$findings" -gt 0 ]; then
    failed=1
    echo "fuzz: $t found a problem (exit $rc); inputs in $work/findings/$t/, log $log:"
    grep -E "ERROR|SUMMARY|fuzz: |runtime error" "$log" | head -5 | sed 's/^/    /'
  fi
done
rm -rf "$work/tmp"
exit "$failed"
