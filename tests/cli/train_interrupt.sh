#!/usr/bin/env bash
# `keypose train` stopped by SIGINT, as Ctrl-C does: it must exit 130 after the running step,
# say how to continue, and leave a whole checkpoint at a step before the end. Before that it is
# paused three times for 3 s (SIGSTOP and SIGCONT, as Ctrl-Z and fg do) under a 2 s device
# timeout: a pause is not a hung device (it once ended a paused run with VK_TIMEOUT).
#   train_interrupt.sh KEYPOSE CONFIG DATA OUT
set -uo pipefail
keypose="$1" config="$2" data="$3" out="$4"
rm -rf "$out"
KEYPOSE_GPU_TIMEOUT_S=2 "$keypose" train --config "$config" --data "$data" --out "$out" --steps 100000 --val-every 100000 --no-tune \
  >"$out.stdout" 2>"$out.stderr" &
pid=$!
# Wait for the first logged steps (the log gets a line every 50 steps), at most 120 s.
for _ in $(seq 1 1200); do
  [ -s "$out/train_log.jsonl" ] && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
for _ in 1 2 3; do
  kill -STOP "$pid"
  sleep 3
  kill -CONT "$pid"
  sleep 1
done
kill -INT "$pid"
wait "$pid"
rc=$?
fail() { echo "train_interrupt: $*"; cat "$out.stderr"; exit 1; }
[ "$rc" -eq 130 ] || fail "exit status $rc, expected 130"
grep -q -- "--resume" "$out.stderr" || fail "no line saying how to continue"
[ -s "$out/model.safetensors" ] && [ -s "$out/optimizer.safetensors" ] || fail "no checkpoint in $out"
step=$(sed -n 's/.*"step": *\([0-9]*\).*/\1/p' "$out/model.json" | head -1)
[ -n "$step" ] && [ "$step" -gt 0 ] && [ "$step" -lt 100000 ] || fail "checkpoint step '$step'"
echo "train_interrupt: stopped at step $step with exit status 130 and a checkpoint"
