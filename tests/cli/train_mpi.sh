#!/usr/bin/env bash
# Data-parallel training under mpirun, two ranks sharing the device (lavapipe):
#  1. 2 ranks x batch 4 with --sync-bn train the same weights and loss curve as 1 process at
#     batch 8 (to float reduction order: weights within 2e-4, batch-norm running statistics within
#     1e-3 relative, losses within 1e-3 relative);
#  2. resumed under mpirun, the run ends exactly where the unbroken one does;
#  3. without --sync-bn it trains, its loss curve within noise of the single process (the mean of
#     the last 10 losses within 25 %), and it is measurably not the synchronized run;
#  4. a failing rank (a truncated image in rank 1's data) ends the whole job within seconds with
#     rank 1's message.
#   train_mpi.sh KEYPOSE MPIRUN CONFIG DATA OUT
set -uo pipefail
keypose="$1" mpirun="$2" config="$3" data="$4" out="$5"
here="$(cd "$(dirname "$0")" && pwd)"
rm -rf "$out" && mkdir -p "$out"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # CI runs as root
export OMPI_MCA_rmaps_base_oversubscribe=1
# In the checked build: Open MPI's own allocations outlive MPI_Finalize in components it has
# already unloaded, which LeakSanitizer cannot attribute or suppress by library; the address and
# undefined-behaviour checks stay on.
[ -n "${ASAN_OPTIONS:-}" ] && export ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=0"
mpi=("$mpirun" --bind-to none)  # unbound: each rank's lavapipe threads may use every core
fail() { echo "train_mpi: $*"; exit 1; }
# --keep-schedule: the recipe's schedule as it is, cut at --steps, so that a run of 12 steps
# resumed to 20 trains what a 20-step run does.
base=(train --config "$config" --log-every 1 --no-tune --quiet --keep-schedule)
common=("${base[@]}" --data "$data" --steps 20)
# The softmax's bias of the integral head gets a zero gradient in exact arithmetic (a constant
# added to every logit changes nothing), so Adam turns its rounding noise into steps of the
# learning rate: it is not compared.
skip=head.prob.conv.bias

"$keypose" "${common[@]}" --batch 8 --out "$out/one" >"$out/one.log" 2>&1 || { cat "$out/one.log"; fail "1 process failed"; }
"${mpi[@]}" -np 2 "$keypose" "${common[@]}" --batch 4 --sync-bn --out "$out/sync" >"$out/sync.log" 2>&1 ||
  { cat "$out/sync.log"; fail "2 ranks with --sync-bn failed"; }
python3 "$here/compare_runs.py" "$out/one" "$out/sync" --weights-atol 2e-4 --stats-rtol 1e-3 --loss-rtol 1e-3 --skip "$skip" ||
  fail "2 ranks x batch 4 with --sync-bn differ from 1 process at batch 8"

"${mpi[@]}" -np 2 "$keypose" "${base[@]}" --data "$data" --steps 12 --batch 4 --sync-bn --out "$out/resumed" >"$out/resumed.log" 2>&1 ||
  { cat "$out/resumed.log"; fail "the first part of the resumed run failed"; }
"${mpi[@]}" -np 2 "$keypose" "${common[@]}" --batch 4 --sync-bn --resume --out "$out/resumed" >>"$out/resumed.log" 2>&1 ||
  { cat "$out/resumed.log"; fail "--resume under mpirun failed"; }
cmp -s "$out/sync/model.safetensors" "$out/resumed/model.safetensors" ||
  fail "the run resumed at step 12 ends with other weights than the unbroken one"

"${mpi[@]}" -np 2 "$keypose" "${common[@]}" --batch 4 --out "$out/local" >"$out/local.log" 2>&1 ||
  { cat "$out/local.log"; fail "2 ranks without --sync-bn failed"; }
python3 - "$out/one" "$out/local" <<'PY' || fail "without --sync-bn the loss curve is not within noise of 1 process"
import json, math, sys
def losses(d):
    return [json.loads(l)["loss"] for l in open(d + "/train_log.jsonl") if '"loss"' in l]
a, b = losses(sys.argv[1]), losses(sys.argv[2])
ma, mb = sum(a[-10:]) / 10, sum(b[-10:]) / 10
print(f"train_mpi: mean of the last 10 losses: 1 process {ma:.4f}, 2 ranks without --sync-bn {mb:.4f}")
sys.exit(0 if len(b) == 20 and all(math.isfinite(x) for x in b) and abs(ma - mb) <= 0.25 * ma else 1)
PY
if python3 "$here/compare_runs.py" "$out/one" "$out/local" --weights-atol 2e-4 --stats-rtol 1e-3 --loss-rtol 1e-3 --skip "$skip" >/dev/null; then
  fail "without --sync-bn the weights equal the synchronized ones: the comparison cannot tell them apart"
fi

cp -r "$data" "$out/bad"
png=$(find "$out/bad" -name '*_L.png' | sort | head -1)
head -c 3000 "$png" >"$png.part" && mv "$png.part" "$png"
start=$(date +%s)
timeout 120 "${mpi[@]}" -np 1 "$keypose" "${common[@]}" --batch 4 --out "$out/failed" : \
  -np 1 "$keypose" "${base[@]}" --steps 20 --batch 4 --data "$out/bad" --out "$out/failed" >"$out/failed.log" 2>&1
rc=$?
took=$(($(date +%s) - start))
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] || { cat "$out/failed.log"; fail "the job with a failing rank exited $rc"; }
[ "$took" -le 30 ] || fail "the job with a failing rank took $took s to stop"
grep -q "error on rank 1 of 2: .*$(basename "$png")" "$out/failed.log" ||
  { cat "$out/failed.log"; fail "no message of rank 1 naming the bad image"; }
echo "train_mpi: --sync-bn equals 1 process at batch 8; resume exact; a failing rank stopped the job in $took s"
