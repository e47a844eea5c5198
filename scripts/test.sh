#!/usr/bin/env bash
# The test command: installs what is missing, builds (Release), runs the whole suite on the
# Vulkan device the engine picks (lavapipe on a machine without a GPU). Extra arguments go to ctest.
#   scripts/test.sh [--sanitize | --sanitize-subset] [CTEST ARGS...]
# --sanitize: the same suite in the checked build (build-asan/: clang, ASan + UBSan, undefined
# behaviour and leaks fatal), plus the fuzz targets' regression inputs (about an hour here).
# --sanitize-subset: what CI runs of it: the tests labelled `sanitize` (the command line, the
# readers', synth's and labeling's suites, the fuzz regressions) with the ray tracer uninstrumented.
set -euo pipefail
cd "$(dirname "$0")/.."
# ctest runs nproc tests at once, and lavapipe starts a thread per core in each: side by side they
# thrash (two trainings at 4.7 samples/s each; with one thread in one of them, 6.2 and 5.3). So one
# lavapipe thread per test unless the caller chose; the demo's test takes every core (its property).
export LP_NUM_THREADS="${LP_NUM_THREADS:-1}"
if [ "${1:-}" = "--sanitize" ] || [ "${1:-}" = "--sanitize-subset" ]; then
  mode="$1"
  shift
  scripts/setup.sh "$mode"
  [ "$mode" = "--sanitize-subset" ] && set -- -L sanitize "$@"
  cd build-asan
  # Leaks inside the Vulkan driver (Mesa's lavapipe and its LLVM) would not be ours: they go in
  # tests/sanitize/lsan.supp, by library and with the reason (none has been needed so far).
  export ASAN_OPTIONS="detect_leaks=1:check_initialization_order=1:strict_init_order=1"
  export LSAN_OPTIONS="suppressions=$PWD/../tests/sanitize/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  # The Vulkan loader unloads lavapipe when a context is destroyed, and what the driver keeps for
  # the process's life (128 bytes in one global, seen 2026-12-21) then reads as leaked from an
  # unknown module, which no suppression can name. Loaded from the start, it stays reachable.
  lvp=/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so
  [ -f "$lvp" ] && export LD_PRELOAD="$lvp${LD_PRELOAD:+:$LD_PRELOAD}"
  exec ctest --output-on-failure -j"$(nproc)" "$@"
fi
scripts/setup.sh
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
