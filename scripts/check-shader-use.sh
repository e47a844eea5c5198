#!/usr/bin/env bash
# Fails when a shader of shaders/ is dispatched by no engine test: reads the logs the engine tests
# wrote (tests/engine/shader_log.cpp) and lists the shaders none of them used. A run of only some
# of the engine tests (ctest -R) cannot tell, and is skipped (exit 77).
#   scripts/check-shader-use.sh LOG_DIR SHADER_DIR ENGINE_TEST_BINARY...
set -euo pipefail
log="$1" shaders="$2"
shift 2
[ -d "$log" ] || { echo "shader check: no logs in $log; did the engine tests run?" >&2; exit 1; }
all=$(for b in "$@"; do
  "$b" --gtest_list_tests | awk -v bin="$(basename "$b")" '/^[^ ]/ {suite = $1} /^  / {print bin ":" suite $1}'
done | sort -u)
ran=$(cat "$log"/*.txt 2>/dev/null | awk '$1 == "test" {print $2}' | sort -u)
missing_tests=$(comm -23 <(echo "$all") <(echo "$ran") | wc -l)
if ((missing_tests > 0)); then
  echo "shader check: skipped, $missing_tests of $(echo "$all" | wc -l) engine tests did not run here (it needs the whole engine suite)"
  exit 77
fi
used=$(cat "$log"/*.txt | awk '$1 == "shader" {print $2}' | sort -u)
registry=$(find "$shaders" -name '*.comp' -printf '%f\n' | sed 's/\.comp$//' | sort -u)
unused=$(comm -23 <(echo "$registry") <(echo "$used"))
if [ -n "$unused" ]; then
  echo "shader check: no engine test dispatches these shaders (each needs a test against its CPU reference):" >&2
  echo "$unused" | sed 's/^/  /' >&2
  exit 1
fi
echo "shader check: all $(echo "$registry" | wc -l) shaders are dispatched by the engine tests"
