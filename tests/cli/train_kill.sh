#!/usr/bin/env bash
# `keypose train` killed with SIGKILL (a lost machine, the OOM killer) at random moments, resumed
# each time: every kill must leave a checkpoint that --resume accepts, and the run must end with
# the weights and optimizer state of an unbroken run, byte for byte (the training is deterministic).
# A checkpoint after every step puts many kills inside a save.
#   train_kill.sh KEYPOSE CONFIG DATA OUT [KILLS]
set -uo pipefail
keypose="$1" config="$2" data="$3" out="$4" kills="${5:-5}"
steps=150
fail() { echo "train_kill: $*"; cat "$out/log" 2>/dev/null | tail -20; exit 1; }
rm -rf "$out" && mkdir -p "$out"
run() {  # run DIR [--resume]: the same training, into DIR (exec: a kill of the job reaches keypose)
  exec "$keypose" train --config "$config" --data "$data" --out "$1" --steps "$steps" --val-every 1 --no-tune --quiet "${@:2}"
}
(run "$out/unbroken") >"$out/log" 2>&1 || fail "the unbroken run failed"
RANDOM=${KEYPOSE_KILL_SEED:-7}
for i in $(seq 1 "$kills"); do
  resume=()
  [ -e "$out/killed/model.json" ] || [ -e "$out/killed/.commit" ] && resume=(--resume)
  run "$out/killed" "${resume[@]}" >>"$out/log" 2>&1 &
  pid=$!
  # Between 0.3 and 2.5 s: start-up, loading, training steps and saves.
  sleep "$(printf '0.%03d' $((RANDOM % 1000)))" && sleep "0.$((3 + RANDOM % 10))" && sleep "$((RANDOM % 2))"
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  step=$(sed -n 's/.*"step": *\([0-9]*\).*/\1/p' "$out/killed/model.json" 2>/dev/null | head -1)
  echo "train_kill: kill $i: checkpoint at step ${step:-none}"
done
resume=()
[ -e "$out/killed/model.json" ] || [ -e "$out/killed/.commit" ] && resume=(--resume)
(run "$out/killed" "${resume[@]}") >>"$out/log" 2>&1 || fail "the run resumed after $kills kills failed"
for f in model.safetensors optimizer.safetensors; do
  cmp -s "$out/unbroken/$f" "$out/killed/$f" || fail "$f differs from the unbroken run's"
done
ls -A "$out/killed" | grep -E '\.next$|^\.commit' && fail "staged files left behind"
grep -q "error" "$out/log" && fail "a run failed before its kill"
[ "$(grep -c '"step":150' "$out/killed/train_log.jsonl")" -eq 1 ] || fail "the log does not end with one line of the last step"
echo "train_kill: $kills kills, resumed each time; the weights and optimizer state equal the unbroken run's"
