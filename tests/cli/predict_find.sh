#!/usr/bin/env bash
# keypose predict and eval without a box (issue 36), on a 4-step tiny model with the finder's head
# (tiny_find.yaml, trained here), whose map peaks nowhere near the default --min-score:
#  0. the model of cli.train, which has no finder's head: predict without a box and eval --find
#     refused before any work, naming the model and what to give instead;
#  1. a single pair: "not found", exit status 3, the JSON saying so, the overlay (heat map and
#     the best place in red) still written;
#  2. the same with --min-score 0: found (exit 0), one object with its keypoints and crop;
#  3. batch mode with --find: every frame searched and in the JSON;
#  4. eval --find prints the finder's numbers and writes them in the JSON;
#  5. --find with --center is refused;
#  6. a finder trained towards the object's mask (tiny_find_mask.yaml beside FINDER_CONFIG).
#   predict_find.sh KEYPOSE FINDER_CONFIG MODEL_WITHOUT_FINDER SAMPLE WORK
set -uo pipefail
keypose=$1 config=$2 plain=$3 sample=$4 work=$5
frame=$sample/bottle_0/texture_5_pose_0
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
pair=(--left "$frame/000001_L.png" --right "$frame/000001_R.png" --camera "$frame/data_params.pbtxt")

"$keypose" predict --model "$plain" "${pair[@]}" --out "$work/plain.json" >"$work/out" 2>&1
status=$?
[ $status -ne 0 ] && [ $status -ne 3 ] || fail "a model without the finder's head: exit status $status: $(cat "$work/out")"
grep -q "has no finder's head.*--center U,V or --box" "$work/out" || fail "the message: $(cat "$work/out")"
grep -q "$plain" "$work/out" || fail "the message does not name the model: $(cat "$work/out")"
[ ! -e "$work/plain.json" ] || fail "a JSON was written for a refused prediction"
"$keypose" eval --model "$plain" --data "$sample" --find --no-familiarity-check --quiet >"$work/out" 2>&1 &&
  fail "eval --find with a model without the finder's head was not refused"
grep -q "has no finder's head" "$work/out" || fail "eval --find's message: $(cat "$work/out")"

model=$work/model
"$keypose" train --config "$config" --data "$sample" --out "$model" --quiet >"$work/out" 2>&1 ||
  fail "training the tiny finder: $(cat "$work/out")"

"$keypose" predict --model "$model" "${pair[@]}" --out "$work/none.json" --overlay "$work/none.png" >"$work/out" 2>&1
status=$?
[ $status -eq 3 ] || fail "not found: exit status $status, not 3: $(cat "$work/out")"
grep -q "not found: the best place.*give the object.s --center" "$work/out" || fail "the message: $(cat "$work/out")"
grep -q '"found": false' "$work/none.json" || fail "the JSON: $(cat "$work/none.json")"
grep -q '"objects": \[\]' "$work/none.json" || fail "the JSON lists objects: $(cat "$work/none.json")"
[ -s "$work/none.png" ] || fail "no overlay for the pair not found"

"$keypose" predict --model "$model" "${pair[@]}" --min-score 0 --out "$work/found.json" --overlay "$work/found.png" \
  >"$work/out" 2>&1 || fail "found with --min-score 0: $(cat "$work/out")"
grep -q "found at (" "$work/out" || fail "the message: $(cat "$work/out")"
python3 - "$work/found.json" <<'PY' || fail "the found JSON"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["found"] is True, j
assert len(j["objects"]) == 1 and len(j["objects"][0]["keypoints"]) == 2, j
assert len(j["objects"][0]["crop"]) == 4 and j["objects"][0]["score"] < 0.5, j
assert j["search"]["min_score"] == 0, j
PY
[ -s "$work/found.png" ] || fail "no overlay for the found pair"

"$keypose" predict --model "$model" --data "$sample" --find --min-score 0 --quiet --out "$work/batch.json" \
  >"$work/out" 2>&1 || fail "batch --find: $(cat "$work/out")"
python3 - "$work/batch.json" <<'PY' || fail "the batch JSON"
import json, sys
j = json.load(open(sys.argv[1]))
assert len(j) == 3 and all(f["found"] and "mean_error_mm" in f and f["source"] for f in j), j
PY

"$keypose" eval --model "$model" --data "$sample" --find --no-familiarity-check --quiet --json "$work/eval.json" \
  >"$work/out" 2>&1 || fail "eval --find: $(cat "$work/out")"
grep -q "finder (score >= 0.50): found in 0 of 3 frames" "$work/out" || fail "eval --find's report: $(cat "$work/out")"
grep -q '"found_share": 0.0' "$work/eval.json" || fail "eval --find's JSON: $(grep -o '"finder".*' "$work/eval.json")"

"$keypose" predict --model "$model" --data "$sample" --find --center 600,400 --quiet >"$work/out" 2>&1 &&
  fail "--find with --center was not refused"
grep -q "leave out --center and --box" "$work/out" || fail "the message: $(cat "$work/out")"
# 6. The mask target (find_target: mask): trained on the sample's masks, the checkpoint says what
#    its map marks, and the search reads it so (found with --min-score 0, as above).
"$keypose" train --config "${config%.yaml}_mask.yaml" --data "$sample" --out "$work/mask" --quiet >"$work/out" 2>&1 ||
  fail "training the tiny finder towards the mask: $(cat "$work/out")"
python3 -c "import json,sys; s=json.load(open(sys.argv[1]))['spec']; assert s['find_head'] and s['find_mask'], s" \
  "$work/mask/model.json" || fail "the mask model's spec"
grep -q '"find_mask": false' "$model/model.json" || fail "the peak model's spec says find_mask: $(grep find_ "$model/model.json")"
"$keypose" predict --model "$work/mask" "${pair[@]}" --min-score 0 --out "$work/mask.json" >"$work/out" 2>&1 ||
  fail "the mask model, --min-score 0: $(cat "$work/out")"
grep -q '"found": true' "$work/mask.json" || fail "the mask model's JSON: $(cat "$work/mask.json")"
echo "predict and eval without a box: no finder refused, not found (exit 3), found, batch, eval --find, refusal, mask target"
