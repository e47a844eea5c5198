#!/usr/bin/env bash
# The RGB-D baseline (issue 38) through the command line, on a corpus rendered with its registered
# depth and a 4-step tiny model (tiny_densefusion.yaml):
#  1. training on data without the depth it reads is refused before any step, naming the file,
#     and leaves no model folder;
#  2. training on the corpus; model.json names the network;
#  3. keypose model prints its layer table;
#  4. eval on the held-out instance: the metrics and the baseline, as for KeyPose;
#  5. predict on a pair with --depth, and in batch mode (each frame's own depth); without --depth
#     refused, naming the flag.
#   densefusion.sh KEYPOSE CONFIG SAMPLE WORK
set -uo pipefail
keypose=$1 config=$2 sample=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }

"$keypose" synth corpus --out "$work/corpus" --objects cup --instances 2 --textures 3 --test-textures 1 \
  --val-textures 1 --poses 1 --frames 3 --width 480 --registered-depth --quiet >"$work/out" 2>&1 ||
  fail "the corpus: $(cat "$work/out")"
scan=$(find "$work/corpus" -name data_params.pbtxt | head -1 | xargs dirname)
[ -f "$scan/000001_Dt.exr" ] && [ -f "$scan/000001_Do.exr" ] || fail "no registered depth in $scan: $(ls "$scan")"

"$keypose" train --config "$config" --data "$sample" --out "$work/refused" --quiet >"$work/out" 2>&1 &&
  fail "training without depth images was not refused"
grep -q "000001_Dt.exr: missing.*depth: sensor" "$work/out" || fail "the refusal: $(cat "$work/out")"
[ ! -e "$work/refused/model.json" ] || fail "a refused run wrote a model"

model=$work/model
"$keypose" train --config "$config" --split "$work/corpus/split.json" --out "$model" --quiet >"$work/out" 2>&1 ||
  fail "training: $(cat "$work/out")"
grep -q '"network": "densefusion"' "$model/model.json" || fail "model.json: $(head -c 600 "$model/model.json")"

"$keypose" model --config "$config" >"$work/out" 2>&1 || fail "keypose model: $(cat "$work/out")"
grep -q "points.global" "$work/out" || fail "the layer table: $(cat "$work/out")"

"$keypose" eval --model "$model" --split "$work/corpus/split.json" --set test_instance --json "$work/eval.json" \
  --quiet >"$work/out" 2>&1 || fail "eval: $(cat "$work/out")"
grep -q "predict-the-mean baseline" "$work/out" || fail "eval's table: $(cat "$work/out")"
grep -q '"mae_mm"' "$work/eval.json" || fail "eval's JSON: $(head -c 400 "$work/eval.json")"

id=000002
pair=(--left "$scan/${id}_L.png" --right "$scan/${id}_R.png" --camera "$scan/data_params.pbtxt"
      --center "$(grep -m1 -A2 'keypoints' "$scan/${id}_L.pbtxt" | sed -n 's/ *u: *//p;s/ *v: *//p' | head -2 | paste -sd,)")
"$keypose" predict --model "$model" "${pair[@]}" --out "$work/none.json" >"$work/out" 2>&1 &&
  fail "predict without --depth was not refused"
grep -q "reads depth.*--depth" "$work/out" || fail "the refusal: $(cat "$work/out")"
"$keypose" predict --model "$model" "${pair[@]}" --depth "$scan/${id}_Dt.exr" --out "$work/pair.json" \
  >"$work/out" 2>&1 || fail "predict with --depth: $(cat "$work/out")"
grep -q '"xyz"' "$work/pair.json" || fail "the prediction: $(head -c 400 "$work/pair.json")"
"$keypose" predict --model "$model" --data "$scan" --quiet --out "$work/batch.json" >"$work/out" 2>&1 ||
  fail "predict --data: $(cat "$work/out")"
grep -q "3 frame" "$work/out" || fail "predict --data: $(cat "$work/out")"
echo "densefusion: refused without depth, trained, evaluated, predicted"
