#!/usr/bin/env bash
# The familiarity check, end to end (issue 33, item 5), on a small model of a small corpus:
#  1. train calibrates it at its end: familiarity.json in the model folder, said on stderr;
#  2. eval counts the frames unlike the training data: of the training frames themselves at most
#     5 % (the limits sit above their 99.5th percentile), every frame checked. Not the held-out
#     textures: with 6 training textures a new one is borderline for this small model (0 of 32
#     flagged in the gcc build, 15 of 32 in the clang ASan build, whose float rounding trains
#     other weights); the demo's 28-texture corpus holds its held-out sets to 5 % (its test);
#  3. predict flags a blank pair (uniform grey, uniform black) as unlike the training data, exit
#     code 0, in its JSON and its summary line; --no-familiarity-check leaves the score out;
#  4. a familiarity.json of another step is not used (a note says so) and keypose calibrate
#     renews it; a model folder without one gets a note; a corrupt one is an error naming it.
# Mutations: the feature distance dropped from the score lets both blank pairs pass (step 3);
# thresholds at the training crops' median instead of their 99.5th percentile flag about half of
# the training frames (step 2).
#   familiarity.sh KEYPOSE CONFIG WORK
set -uo pipefail
keypose=$1 config=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
json() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

"$keypose" synth corpus --out "$work/corpus" --objects bottle --instances 2 --heldout-instances 0 --textures 8 \
  --test-textures 2 --val-textures 0 --poses 1 --frames 8 --width 480 --seed 3 --quiet || fail "synth corpus"
"$keypose" train --config "$config" --split "$work/corpus/split.json" --out "$work/model" 2>"$work/train.err" >/dev/null ||
  fail "train: $(tail -3 "$work/train.err")"
grep -q "familiarity check of $work/model: calibrated on 96 training frames" "$work/train.err" ||
  fail "train did not say it calibrated: $(grep -i famil "$work/train.err")"
[ -s "$work/model/familiarity.json" ] || fail "no familiarity.json"

"$keypose" eval --model "$work/model" --split "$work/corpus/split.json" --set train --json "$work/eval.json" \
  --quiet >"$work/eval.out" || fail "eval"
grep -q "familiarity check: [0-9]* of 96 frames" "$work/eval.out" || fail "eval's line: $(cat "$work/eval.out")"
[ "$(json "$work/eval.json" "j['familiarity']['checked']")" = 96 ] || fail "eval checked $(json "$work/eval.json" "j['familiarity']")"
[ "$(json "$work/eval.json" "j['familiarity']['share'] <= 0.05")" = True ] ||
  fail "training frames flagged: $(json "$work/eval.json" "j['familiarity']")"

# A blank pair: uniform grey and uniform black, at the corpus's image size, as PNGs.
mkdir -p "$work/blank"
cp "$work/corpus/bottle_0/texture_0_pose_0/data_params.pbtxt" "$work/blank/"
/usr/bin/python3 - "$work/blank" <<'PY' || fail "writing the blank pair"
import struct, sys, zlib
def png(path, w, h, grey):
    rows = b"".join(b"\0" + bytes([grey]) * (3 * w) for _ in range(h))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
for i, g in ((1, 128), (2, 0)):
    for side in "LR":
        png(f"{sys.argv[1]}/{i:06d}_{side}.png", 480, 270, g)
PY
"$keypose" predict --model "$work/model" --data "$work/blank" --center 240,135 --out "$work/blank.json" \
  >"$work/blank.out" 2>"$work/blank.err" || fail "predict on the blank pairs: $(cat "$work/blank.err")"
grep -q "2 of 2 frame(s) unlike the training data" "$work/blank.out" || fail "the summary line: $(cat "$work/blank.out")"
[ "$(grep -c "warning: .*unlike the training data" "$work/blank.err")" = 2 ] || fail "the warnings: $(cat "$work/blank.err")"
[ "$(json "$work/blank.json" "all(p['familiarity']['unfamiliar'] for p in j)")" = True ] ||
  fail "the JSON: $(json "$work/blank.json" "[p['familiarity'] for p in j]")"
"$keypose" predict --model "$work/model" --data "$work/blank" --center 240,135 --out "$work/off.json" \
  --no-familiarity-check --quiet >/dev/null || fail "predict --no-familiarity-check"
[ "$(json "$work/off.json" "any('familiarity' in p for p in j)")" = False ] || fail "--no-familiarity-check scored"

cp -a "$work/model" "$work/stale"
/usr/bin/python3 - "$work/stale/familiarity.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); j["step"] += 1; json.dump(j, open(sys.argv[1], "w"))
PY
"$keypose" predict --model "$work/stale" --data "$work/blank" --center 240,135 --out "$work/stale.json" --quiet \
  2>"$work/stale.err" >/dev/null || fail "predict with a stale check"
grep -q "familiarity.json was calibrated at step [0-9]*, the model is at step [0-9]*: no familiarity check" "$work/stale.err" ||
  fail "the stale note: $(cat "$work/stale.err")"
"$keypose" calibrate --model "$work/stale" --split "$work/corpus/split.json" --quiet >/dev/null || fail "calibrate"
"$keypose" predict --model "$work/stale" --data "$work/blank" --center 240,135 --out "$work/renewed.json" --quiet \
  2>"$work/renewed.err" >/dev/null || fail "predict after calibrate"
[ -s "$work/renewed.err" ] && fail "a note after calibrate: $(cat "$work/renewed.err")"
cmp -s <(json "$work/renewed.json" "[p['familiarity'] for p in j]") <(json "$work/blank.json" "[p['familiarity'] for p in j]") ||
  fail "calibrate gave another check than train's"

rm "$work/stale/familiarity.json"
"$keypose" predict --model "$work/stale" --data "$work/blank" --center 240,135 --out "$work/none.json" 2>"$work/none.err" \
  >/dev/null || fail "predict without a check"
grep -q "has no familiarity.json: no familiarity check (keypose calibrate adds it)" "$work/none.err" ||
  fail "the note: $(cat "$work/none.err")"
echo '{"format": "keypose-familiarity", "layers": [' >"$work/stale/familiarity.json"
"$keypose" predict --model "$work/stale" --data "$work/blank" --center 240,135 --quiet 2>"$work/bad.err" >/dev/null &&
  fail "a corrupt familiarity.json was accepted"
grep -q "stale/familiarity.json" "$work/bad.err" || fail "the error does not name the file: $(cat "$work/bad.err")"
echo "the familiarity check: calibrated by train, training frames familiar, blank pairs flagged, stale and corrupt files handled"
