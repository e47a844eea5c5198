#!/usr/bin/env bash
# The tool on the paths a GPU takes and lavapipe does not (issue 34), end to end:
#  1. a 20-step training run of the CPU recipe and keypose predict with the race check on
#     (KEYPOSE_RACE_CHECK=1: barrier-free runs recorded in reverse, pushed addresses checked) and
#     device memory unmapped (KEYPOSE_DISCRETE_MEMORY=1: every upload and download through
#     staging); the predictions equal those of the plain path to 1e-5;
#  2. injected faults during keypose train (KEYPOSE_INJECT_VK): a lost device and a timed-out
#     submit end the run with exit code 1 and a message naming the fault and the last checkpoint,
#     which --resume continues to the end; out of device memory from the first allocation on
#     ends it the same way, with the sizes, and leaves the checkpoint as it was.
#   gpu_paths.sh KEYPOSE CONFIG DATA WORK
set -uo pipefail
keypose=$1 config=$2 data=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
train() { "$keypose" train --config "$config" --data "$data" --steps 20 --no-tune --quiet "$@"; }

KEYPOSE_RACE_CHECK=1 KEYPOSE_DISCRETE_MEMORY=1 train --out "$work/model" >/dev/null 2>"$work/train.err" ||
  fail "training with the race check and unmapped memory: $(tail -3 "$work/train.err")"
"$keypose" predict --model "$work/model" --data "$data" --out "$work/plain.json" --quiet --no-familiarity-check \
  >/dev/null || fail "predict"
KEYPOSE_RACE_CHECK=1 KEYPOSE_DISCRETE_MEMORY=1 "$keypose" predict --model "$work/model" --data "$data" \
  --out "$work/checked.json" --quiet --no-familiarity-check >/dev/null 2>"$work/predict.err" ||
  fail "predict with the race check and unmapped memory: $(cat "$work/predict.err")"
/usr/bin/python3 - "$work/plain.json" "$work/checked.json" <<'PY' || fail "the predictions differ"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:])
worst = max(abs(x - y) for p, q in zip(a, b) for k, l in zip(p["keypoints"], q["keypoints"]) for x, y in zip(k["uvd"], l["uvd"]))
print(f"largest uvd difference {worst:.2e} px")
sys.exit(0 if len(a) == len(b) == 3 and worst < 1e-5 else 1)
PY

# A lost device at the 15th submit, then a timed-out one at the 15th of the resumed run.
for fault in vkQueueSubmit=VK_ERROR_DEVICE_LOST@15 vkWaitForFences=VK_TIMEOUT@15; do
  resume=()
  [ -e "$work/faulty/model.json" ] && resume=(--resume)
  KEYPOSE_INJECT_VK=$fault train --out "$work/faulty" "${resume[@]}" >/dev/null 2>"$work/fault.err"
  rc=$?
  [ $rc = 1 ] || fail "$fault: exit code $rc (expected 1): $(cat "$work/fault.err")"
  result=${fault#*=}
  grep -q "${result%@*}" "$work/fault.err" || fail "$fault: the message does not name the fault: $(cat "$work/fault.err")"
  grep -q "The last checkpoint written is step [0-9]* in $work/faulty (--resume continues from it)" "$work/fault.err" ||
    fail "$fault: the message does not name the checkpoint: $(cat "$work/fault.err")"
done
before=$(md5sum "$work/faulty/model.safetensors")
KEYPOSE_INJECT_VK=vkAllocateMemory=VK_ERROR_OUT_OF_DEVICE_MEMORY@1+ train --out "$work/faulty" --resume >/dev/null \
  2>"$work/oom.err"
rc=$?
[ $rc = 1 ] || fail "out of memory: exit code $rc: $(cat "$work/oom.err")"
grep -q "out of device memory: could not allocate a block of [0-9.]* MiB (VK_ERROR_OUT_OF_DEVICE_MEMORY)" "$work/oom.err" ||
  fail "the out-of-memory message: $(cat "$work/oom.err")"
[ "$(md5sum "$work/faulty/model.safetensors")" = "$before" ] || fail "the failed run changed the checkpoint"
train --out "$work/faulty" --resume >/dev/null 2>"$work/resume.err" || fail "--resume after the faults: $(cat "$work/resume.err")"
grep -q '"step": 20' "$work/faulty/model.json" || fail "the resumed run did not reach step 20"
[ -e "$work/faulty/.lock" ] && fail "a run left .lock"
echo "the GPU paths: race-checked and unmapped training and prediction, faults ended cleanly and resumed"
