#!/usr/bin/env bash
# The CLI harness (expect_success.cmake) checked on commands whose outcome is known: a command
# that prints the expected text and exits 1 fails it (with CTest's PASS_REGULAR_EXPRESSION, which
# ignores the exit code, it passed); so does one killed by a signal, and one that exits 0 without
# the text; one that exits 0 with it passes.
#   harness_self_test.sh EXPECT_SUCCESS_CMAKE
set -uo pipefail
script=$1
run() {  # run EXPECT COMMAND: the harness's exit code
  cmake "-DCMD=$2" "-DEXPECT=$1" -P "$script" >/dev/null 2>&1
}
status=0
check() {  # check WANT(pass|fail) WHAT EXPECT COMMAND
  if run "$3" "$4"; then got=pass; else got=fail; fi
  if [ "$got" = "$1" ]; then echo "ok: $2 -> $got"; else echo "WRONG: $2 -> $got, want $1"; status=1; fi
}
check fail "exit 1 after the expected text on stderr" "samples per s" "sh;-c;echo 12 samples per s >&2 && exit 1"
check fail "exit 1 after the expected text on stdout" "samples per s" "sh;-c;echo 12 samples per s && exit 1"
check fail "killed by SIGKILL after the expected text" "samples per s" "sh;-c;echo 12 samples per s && kill -9 \$\$"
check fail "exit 0 without the expected text" "samples per s" "sh;-c;echo nothing"
check pass "exit 0 with the expected text on stderr" "samples per s" "sh;-c;echo 12 samples per s >&2"
check pass "exit 0, no pattern asked" "" "true"
[ $status = 0 ] && echo "the harness fails every failing command"
exit $status
