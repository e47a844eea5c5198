#!/usr/bin/env bash
# The optional PyTorch peer benchmark (bench/pytorch_peer.py) on the tiny config: it must build the
# network keypose describes and report both sides. Skipped (77) where Debian's python3-torch is
# not installed: the peer is never a dependency.
set -euo pipefail
KEYPOSE="$1" CONFIG="$2" SCRIPT="$3"
if ! /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "python3-torch is not installed: skipped"
  exit 77
fi
out=$(mktemp)
trap 'rm -f "$out"' EXIT
/usr/bin/python3 "$SCRIPT" --config "$CONFIG" --train --reps 2 --rounds 2 --keypose "$KEYPOSE" --json >"$out"
/usr/bin/python3 - "$out" "$KEYPOSE" "$CONFIG" <<'PY'
import json, subprocess, sys
r = json.load(open(sys.argv[1]))
spec = json.loads(subprocess.run([sys.argv[2], "model", "--config", sys.argv[3], "--json"], check=True,
                                 capture_output=True, text=True).stdout)
assert r["model"]["channels"] == spec["channels"] and r["model"]["dilations"] == spec["dilations"], r["model"]
assert r["batch"] == spec["batch_size"], r["batch"]
assert len(r["rounds"]) == 2 and all({"torch", "keypose"} <= set(x) for x in r["rounds"]), r["rounds"]
for who in ("torch", "keypose"):
    for k in ("inference_ms_per_sample", "train_ms_per_step", "train_samples_per_s"):
        assert r["median"][who][k] > 0, (who, k)
print("peer benchmark: PyTorch %.1f, keypose %.1f training ms/step" %
      (r["median"]["torch"]["train_ms_per_step"], r["median"]["keypose"]["train_ms_per_step"]))
PY
