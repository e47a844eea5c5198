#!/usr/bin/env bash
# keypose ablate (issue 37) on the CLI corpus with the tiny model, 2 steps per variant, one seed:
#  1. every variant trained (its config the base with its one part changed) and evaluated on the
#     held-out texture, the held-out instance and the real frames, its predictions drawn; the table
#     (JSON on stdout and in ablation.json, Markdown in ablation.md) has every variant under every
#     set, the plots exist; no_sym is left out (the tiny base has no symmetric keypoints);
#  2. a rerun, the study folder moved, trains and evaluates nothing and writes the same table
#     (one variant's markers written as before they were portable: absolute paths);
#  3. other --steps for one variant trains that one again, and only it;
#  4. a symmetric base: no_sym trained without the permutation loss, scored under the symmetry, the
#     symmetric keypoints' errors and spread apart (none where a crop fits no frame); eval --sym
#     scores no worse than without and is checked;
#  5. an unknown variant, no_sym for a base without symmetric keypoints and a split without a
#     held-out set are refused before any training.
#   ablate.sh KEYPOSE SPLIT CONFIG WORK
set -uo pipefail
keypose=$1 split=$2 config=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
out=$work/study
"$keypose" ablate --split "$split" --config "$config" --out "$out" --steps 2 --seeds 1 --json \
  >"$work/table.json" 2>"$work/log" || fail "the study failed: $(tail -5 "$work/log")"
python3 - "$work/table.json" "$out" <<'PY' || exit 1
import json, os, sys
t = json.load(open(sys.argv[1])); out = sys.argv[2]
names = [v["name"] for v in t["variants"]]
want = ["full", "mono", "late_fusion", "no_projection", "regression", "crop_1.5x", "crop_2x"]
problems = []
if names != want: problems.append(f"variants {names}, expected {want}")
if json.load(open(os.path.join(out, "ablation.json"))) != t: problems.append("ablation.json differs from stdout")
md = open(os.path.join(out, "ablation.md")).read()
for v in t["variants"]:
    for s in ("test_texture", "test_instance", "real"):
        if s not in v["sets"]: problems.append(f"{v['name']}: no {s}")
    for s in ("test_texture", "test_instance"):
        e = v["sets"].get(s, {})
        if v["name"] in ("full", "mono", "late_fusion", "no_projection", "regression") and not (
                e.get("frames", 0) > 0 and e["mean"]["mae_mm"] > 0 and e["mean"]["p99_mm"] >= e["mean"]["p90_mm"]):
            problems.append(f"{v['name']} on {s}: {e}")
    if md.count("| " + v["name"] + " |") != 3: problems.append(f"{v['name']}: not once per set in ablation.md")
    if not os.path.exists(os.path.join(out, "runs", v["name"] + "-seed1", "best", "model.json")):
        problems.append(f"{v['name']}: no trained model")
    pngs = [f for f in os.listdir(v["overlays"]) if f.endswith(".png")] if os.path.isdir(v["overlays"]) else []
    if len(pngs) != 3: problems.append(f"{v['name']}: {len(pngs)} overlays in {v['overlays']}, expected 3")
def config(name): return open(next(v["config"] for v in t["variants"] if v["name"] == name)).read()
for name, line in (("mono", "use_stereo: false"), ("late_fusion", "late_fusion: true"), ("regression", "use_regress: true"),
                   ("no_projection", "loss_proj: 0"), ("crop_2x", "crop: [192, 160, 42]"), ("full", "use_stereo: true")):
    if line not in config(name): problems.append(f"{name}'s config has no '{line}'")
if t["variants"][0]["sets"]["test_texture"]["mean"] == t["variants"][1]["sets"]["test_texture"]["mean"]:
    problems.append("mono scores exactly as the full model")
for s in ("test_texture", "test_instance", "real"):
    if s not in t["baseline"]: problems.append(f"no baseline for {s}")
    if open(t["plots"][s], "rb").read(8) != b"\x89PNG\r\n\x1a\n": problems.append(f"{t['plots'][s]}: not a PNG")
if problems:
    print("FAILED:", *problems, sep="\n  "); sys.exit(1)
PY
[ "$(grep -c '^      \$ keypose train' "$work/log")" = 7 ] || fail "expected 7 trainings: $(grep -c '\$ keypose train' "$work/log")"

# mono's markers as versions before portable markers wrote them: the folder's absolute paths
sed -i "s#<out>#$out#g" "$out"/.steps/*-mono-seed1*
grep -q "$out/runs/mono-seed1" "$out/.steps/train-mono-seed1.done" || fail "mono's marker holds no path inside the folder"
mv "$out" "$work/moved"  # a user's study folder moved or renamed: hours of training still reused
"$keypose" ablate --split "$split" --config "$config" --out "$work/moved" --steps 2 --seeds 1 --json \
  >"$work/again.json" 2>"$work/log2" || fail "the rerun failed: $(tail -5 "$work/log2")"
[ "$(grep -c 'reused: finished by an earlier run' "$work/log2")" = 35 ] || fail "the rerun did not reuse all 35 steps"
! grep -q '\$ keypose' "$work/log2" || fail "the rerun ran: $(grep '\$ keypose' "$work/log2" | head -2)"
sed "s#$work/moved#$out#g" "$work/again.json" | cmp -s "$work/table.json" - || fail "the rerun's table differs"
mv "$work/moved" "$out"

"$keypose" ablate --split "$split" --config "$config" --out "$out" --steps 3 --seeds 1 --variants mono --quiet \
  >"$work/out3" 2>&1 || fail "the mono rerun failed: $(tail -5 "$work/out3")"
[ "$(grep -c '^      \$ keypose' "$work/out3")" = 5 ] ||
  fail "--steps 3 for mono: expected its training, 3 evaluations and its overlays to run"
grep -q '^| mono |' "$work/out3" || fail "the mono table: $(cat "$work/out3")"

# The permutation loss's study on a symmetric base (tiny_sym.yaml beside the tiny config): no_sym
# trains with sym [0] but is scored, as full, under the base's symmetry; the table gives the
# symmetric keypoints' error and spread apart, as the evaluations have them, and no such row for
# crop_1.5x on the real frames, whose crops do not fit them.
"$keypose" ablate --split "$split" --config "$(dirname "$config")/tiny_sym.yaml" --out "$work/sym" --steps 2 \
  --seeds 1 --variants full,no_sym,crop_1.5x --json >"$work/sym.json" 2>"$work/sym.log" ||
  fail "the symmetric study failed: $(tail -5 "$work/sym.log")"
python3 - "$work/sym.json" "$work/sym" <<'PY' || exit 1
import json, os, sys
t = json.load(open(sys.argv[1])); out = sys.argv[2]
problems = []
if [v["name"] for v in t["variants"]] != ["full", "crop_1.5x", "no_sym"]:
    problems.append(f"variants {[v['name'] for v in t['variants']]}")
# crop_1.5x's crops do not fit the real frames: no frame scored there, so no symmetric row.
if "symmetric_keypoints" in t["variants"][1]["sets"]["real"] or t["variants"][1]["sets"]["real"]["frames"] != 0:
    problems.append(f"crop_1.5x on the real frames: {t['variants'][1]['sets']['real']}")
if t.get("sym") != [0, 1]: problems.append(f"the table's sym: {t.get('sym')}")
if "sym: [0]" not in open(t["variants"][2]["config"]).read(): problems.append("no_sym's config does not train with sym [0]")
md = open(os.path.join(out, "ablation.md")).read()
if md.count("Symmetric keypoints [0,1]") != 3: problems.append("ablation.md: no symmetric-keypoint table per set")
for v in t["variants"]:
    for s in ("test_texture", "test_instance"):
        e = json.load(open(os.path.join(out, "runs", f"{v['name']}-seed1-eval-{s}.json")))
        if e.get("scored_sym") != [0, 1]: problems.append(f"{v['name']} on {s} scored under {e.get('scored_sym')}")
        k = e["keypoint_mae_mm"]
        if len(k) != 2 or abs(sum(k) / 2 - e["overall"]["mae_mm"]) > 1e-6 * max(1, e["overall"]["mae_mm"]):
            problems.append(f"{v['name']} on {s}: per-keypoint errors {k} do not average to {e['overall']['mae_mm']}")
        if not 0 <= e.get("symmetric_spread", -1) == v["sets"][s]["symmetric_keypoints"]["spread"]:
            problems.append(f"{v['name']} on {s}: spread {e.get('symmetric_spread')} against the table's")
        got = v["sets"][s]["symmetric_keypoints"]["symmetric_mm"]
        if abs(got - sum(k) / 2) > 1e-9: problems.append(f"{v['name']} on {s}: symmetric_mm {got}, from the eval {k}")
        # The pair by its direction in the image: six bins over [0, 180) holding every sample, the
        # pair's error over them (weighted by samples) the two keypoints' mean error.
        bins = e.get("symmetric_by_direction", [])
        n = sum(b["samples"] for b in bins)
        if len(bins) != 6 or bins[0]["from_deg"] != 0 or bins[-1]["to_deg"] != 180 or n != e["overall"]["samples"]:
            problems.append(f"{v['name']} on {s}: symmetric_by_direction {bins} against {e['overall']['samples']} samples")
        elif abs(sum(b["samples"] * (b["pair_mae_mm"] or 0) for b in bins) / n - sum(k) / 2) > 1e-6 * max(1, sum(k)):
            problems.append(f"{v['name']} on {s}: the bins' pair error does not average to the keypoints' {k}")
        turned = sum(b["samples"] * (b["direction_error_deg"] or 0) for b in bins) / max(1, n)
        if not 0 <= turned <= 90 or abs(v["sets"][s]["symmetric_keypoints"]["direction_error_deg"] - turned) > 1e-9:
            problems.append(f"{v['name']} on {s}: direction error {turned} against the table's")
        row = f"| {v['name']} | {got:.2f} | none | {e['symmetric_spread']:.2f} | {turned:.1f} |"
        if row not in md: problems.append(f"ablation.md has no row '{row}'")
if problems:
    print("FAILED:", *problems, sep="\n  "); sys.exit(1)
PY
# A study of crop_1.5x alone (its steps reused): no frame of the real set is scored, so no baseline
# row of zeros there, and the other sets still have theirs.
"$keypose" ablate --split "$split" --config "$(dirname "$config")/tiny_sym.yaml" --out "$work/sym" --steps 2 \
  --seeds 1 --variants crop_1.5x --json >"$work/crop.json" 2>"$work/crop.log" ||
  fail "the crop_1.5x study failed: $(tail -5 "$work/crop.log")"
python3 - "$work/crop.json" "$work/sym/ablation.md" <<'PY' || exit 1
import json, sys
t = json.load(open(sys.argv[1])); md = open(sys.argv[2]).read()
if "real" in t["baseline"] or sorted(t["baseline"]) != ["test_instance", "test_texture"]:
    sys.exit(f"FAILED: the baseline's sets {sorted(t['baseline'])}")
if "| predict the mean | 0.00 |" in md: sys.exit("FAILED: ablation.md has a baseline row of zeros")
if md.count("| predict the mean |") != 2: sys.exit(f"FAILED: {md.count('| predict the mean |')} baseline rows")
PY
grep -q "reused" "$work/crop.log" || fail "the crop_1.5x study did not reuse its steps: $(tail -3 "$work/crop.log")"
# eval --sym: the best order under a symmetry never scores worse than the labelled order; an index
# outside the model's keypoints is refused, naming it.
model=$work/sym/runs/no_sym-seed1/best
"$keypose" eval --model "$model" --split "$split" --json "$work/plain.json" --no-familiarity-check --quiet \
  >/dev/null 2>&1 || fail "eval of no_sym failed"
"$keypose" eval --model "$model" --split "$split" --sym 0,1 --json "$work/swapped.json" --no-familiarity-check \
  --quiet >/dev/null 2>&1 || fail "eval --sym 0,1 failed"
python3 -c "
import json, sys; a, b = (json.load(open(f))['overall']['mae_mm'] for f in sys.argv[1:])
sys.exit(0 if b <= a + 1e-9 else 1)" "$work/plain.json" "$work/swapped.json" || fail "--sym scored worse than none"
"$keypose" eval --model "$model" --split "$split" --sym 0,5 >"$work/out" 2>&1 && fail "eval --sym 0,5 was not refused"
grep -q "eval --sym: keypoint 5 is outside \[0, 2)" "$work/out" || fail "the message: $(cat "$work/out")"

"$keypose" ablate --split "$split" --config "$config" --out "$work/bad" --variants teapot >"$work/out" 2>&1 &&
  fail "an unknown variant was not refused"
grep -q "teapot" "$work/out" && grep -q "late_fusion" "$work/out" || fail "the message: $(cat "$work/out")"
"$keypose" ablate --split "$split" --config "$config" --out "$work/bad" --variants no_sym >"$work/out" 2>&1 &&
  fail "no_sym for a base without symmetric keypoints was not refused"
grep -q "no_sym changes nothing of .*no symmetric keypoints" "$work/out" || fail "the message: $(cat "$work/out")"
"$keypose" ablate --split "$split" --config "$config" --out "$work/bad" --variants densefusion_sensor >"$work/out" 2>&1 &&
  fail "an RGB-D baseline with the real frames (no depth) was not refused"
grep -q "densefusion_sensor reads registered depth.*--no-real" "$work/out" || fail "the message: $(cat "$work/out")"
python3 -c "
import json, sys; s = json.load(open(sys.argv[1])); del s['sets']['test_instance']
json.dump(s, open(sys.argv[2], 'w'))" "$split" "$(dirname "$split")/no_instance_split.json"
"$keypose" ablate --split "$(dirname "$split")/no_instance_split.json" --config "$config" --out "$work/bad" >"$work/out" 2>&1 &&
  fail "a split without test_instance was not refused"
grep -q "no sequences in set 'test_instance'" "$work/out" || fail "the message: $(cat "$work/out")"
[ ! -d "$work/bad/runs" ] || fail "a refused study left runs behind"
rm -f "$(dirname "$split")/no_instance_split.json"
echo "ablate: every variant trained and evaluated on every set, the table and plots, reruns reuse, refusals"
