#!/usr/bin/env bash
# What a new user tripped over (issue 33), one case per call, each checking the exit code, the
# message word for word where it matters and what is on disk:
#   new_user.sh CASE KEYPOSE SAMPLE MODEL SCAN WORK
# CASE: config_typo, board_typo, device_after_subcommand, raw_pairs, center_outside, resume_past_end,
#       steps_scale_schedule, tuning_progress, scaled_board, truncated_png, labels_as_camera, object_name,
#       bop_camera_size
set -uo pipefail
case_name=$1 keypose=$2 sample=$3 model=$4 scan=$5 work=$6/$1
frame=$sample/bottle_0/texture_5_pose_0
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED ($case_name): $*"; exit 1; }
# expect_error MESSAGE COMMAND...: the command exits 1 and its stderr holds MESSAGE (fixed text).
expect_error() {
  local want=$1
  shift
  "$@" >"$work/out" 2>"$work/err"
  local rc=$?
  [ $rc = 1 ] || fail "exit $rc (want 1) from: $* -- $(tail -3 "$work/err")"
  grep -qF -- "$want" "$work/err" || fail "stderr lacks: $want -- got: $(cat "$work/err")"
}
case $case_name in
config_typo)  # a typo is an error with the closest key, --lenient a warning, before or after the subcommand
  printf 'default_file: %s\nmodel_params:\n  num_filter: 16\n' "$(dirname "$0")/../configs/tiny.yaml" >"$work/typo.yaml"
  expect_error "typo.yaml:3: unknown key 'model_params.num_filter'; did you mean 'model_params.num_filters'?" \
    "$keypose" train --config "$work/typo.yaml" --data "$sample" --out "$work/model" --steps 1
  [ -e "$work/model" ] && fail "the refused run left $work/model"
  "$keypose" model --config "$work/typo.yaml" --lenient >"$work/out" 2>"$work/err" || fail "--lenient did not read it"
  grep -qF "did you mean 'model_params.num_filters'? (ignored: --lenient)" "$work/err" || fail "no warning: $(cat "$work/err")"
  "$keypose" --lenient model --config "$work/typo.yaml" >/dev/null 2>&1 || fail "--lenient before the subcommand"
  ;;
board_typo)  # tagsize: 0.03 once left the default 0.05 in place without a word
  sed 's/^tag_size:/tagsize:/' "$scan/board.yaml" >"$work/board.yaml"
  expect_error "board.yaml:2: unknown key 'tagsize'; did you mean 'tag_size'?" \
    "$keypose" label detect --scan "$scan" --board "$work/board.yaml" --out "$work/labels" --quiet
  ;;
device_after_subcommand)  # --device works after the subcommand too
  "$keypose" devices --device 0 --json >"$work/out" 2>"$work/err" || fail "devices --device 0: $(cat "$work/err")"
  grep -q '"chosen": 0' "$work/out" || fail "device 0 not chosen: $(cat "$work/out")"
  expect_error "no-such-gpu matches no Vulkan device" "$keypose" model --config "$(dirname "$0")/../configs/tiny.yaml" \
    --device no-such-gpu
  ;;
raw_pairs)  # a folder of raw pairs (images and data_params.pbtxt, no labels)
  mkdir -p "$work/capture"
  cp "$frame"/0*_L.png "$frame"/0*_R.png "$frame/data_params.pbtxt" "$work/capture/"
  n=$(ls "$work"/capture/*_L.png | wc -l)
  # Without a box the finder would search each pair (issue 36); the 4-step model has no finder's
  # head, so it is refused before any frame, saying what to give, and nothing is written.
  "$keypose" predict --model "$model" --data "$work/capture" --quiet --out "$work/searched.json" >"$work/out" 2>&1 &&
    fail "predict on raw pairs without a box, with a model that cannot find: not refused"
  grep -q "has no finder's head.*--center U,V or --box X,Y,W,H" "$work/out" || fail "the message: $(cat "$work/out")"
  [ ! -e "$work/searched.json" ] || fail "searched.json written for a refused run"
  "$keypose" predict --model "$model" --data "$work/capture" --box 380,380,80,120 --quiet --out "$work/preds.json" \
    --overlay "$work/overlays" >"$work/out" 2>"$work/err" || fail "predict on raw pairs: $(cat "$work/err")"
  python3 -c "import json,sys; p=json.load(open(sys.argv[1])); sys.exit(0 if len(p)==int(sys.argv[2]) and all(len(x['keypoints'])>0 and 'mean_error_mm' not in x for x in p) else 1)" \
    "$work/preds.json" "$n" || fail "not $n predictions without errors in preds.json"
  [ "$(ls "$work"/overlays/*.png | wc -l)" = "$n" ] || fail "not $n overlays"
  # Each overlay is the 1280x720 frame with the enlarged crop area beside it (the README's
  # promise; it was left out at every size the demo uses).
  for png in "$work"/overlays/*.png; do
    python3 -c "import struct,sys; w,h=struct.unpack('>II', open(sys.argv[1],'rb').read()[16:24]); sys.exit(0 if w > 1280 + 100 and h == 720 else 1)" \
      "$png" || fail "$png: not the frame with a panel beside it"
  done
  expect_error "have no labels (000001_L.pbtxt and the others are missing): training and evaluation need labelled frames" \
    "$keypose" eval --model "$model" --data "$work/capture" --quiet
  ;;
center_outside)  # the valid range in the user's image pixels
  expect_error "predict: the crop centre (5000, 100) lies outside the 1280x720 image's range where this model's crops fit: u from " \
    "$keypose" predict --model "$model" --left "$frame/000001_L.png" --right "$frame/000001_R.png" \
    --camera "$frame/data_params.pbtxt" --center 5000,100
  ;;
resume_past_end)  # --resume --steps N below the checkpoint's step is an error, not "step 460 of 410, loss 0"
  cp -a "$model" "$work/model"
  step=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['step'])" "$work/model/model.json")
  expect_error "is at step $step, past the 1 steps asked for; nothing to train (give --steps more than $step)" \
    "$keypose" train --config "$(dirname "$0")/../configs/tiny.yaml" --data "$sample" --out "$work/model" --resume \
    --steps 1 --no-tune
  ;;
steps_scale_schedule)  # --steps other than the config's scales the schedule, and says so
  "$keypose" train --config "$(dirname "$0")/../../configs/small_cpu.yaml" --data "$sample" --out "$work/model" \
    --steps 3 --batch 2 --no-tune --val-every 100 >"$work/out" 2>"$work/err" || fail "train: $(tail -3 "$work/err")"
  grep -qF -- "--steps 3 of a 2400-step config: its schedule is scaled by 0.00125 (learning rate 0.001 to step 2, down to 5e-05 at step 3)" \
    "$work/err" || fail "no schedule note: $(cat "$work/err")"
  grep -q "learning_rate: \[2, 3," "$work/model/model.json" || fail "the checkpoint's config is not the scaled one"
  # The progress line shows the terms that count (small_cpu has no projection loss), each times
  # its weight, so that they add up to the loss.
  grep -q "train 3/3 .*loss [0-9.]* (kp [0-9.]*, prob [0-9.]* x 0.001) lr" "$work/err" || fail "progress: $(grep 'train 3/3' "$work/err")"
  grep "^train [0-9]" "$work/err" | grep -q "proj" && fail "an inactive projection term is shown"
  "$keypose" train --config "$(dirname "$0")/../../configs/small_cpu.yaml" --data "$sample" --out "$work/kept" \
    --steps 2 --batch 2 --no-tune --keep-schedule --quiet 2>"$work/err" || fail "--keep-schedule: $(tail -3 "$work/err")"
  grep -q "learning_rate: \[1200, 2400," "$work/kept/model.json" || fail "--keep-schedule changed the schedule"
  ;;
tuning_progress)  # the first run of a model shape says that it times kernels (it was silent for minutes)
  KEYPOSE_CACHE_DIR=$work/cache "$keypose" train --config "$(dirname "$0")/../configs/tiny.yaml" --data "$sample" \
    --out "$work/model" --steps 1 >"$work/out" 2>"$work/err" || fail "train: $(tail -3 "$work/err")"
  grep -q "timing kernel variants for this device (training, new shapes; once, then cached): 1 of [0-9]* layers" "$work/err" ||
    fail "no tuning note: $(cat "$work/err")"
  KEYPOSE_CACHE_DIR=$work/cache "$keypose" train --config "$(dirname "$0")/../configs/tiny.yaml" --data "$sample" \
    --out "$work/model" --steps 1 --overwrite >"$work/out" 2>"$work/err" || fail "train again"
  grep -q "timing kernel variants" "$work/err" && fail "the cached shapes were timed again"
  ;;
scaled_board)  # a board file 10 % off the print is refused before any click, with the factor
  # every length (the numbers with a decimal point: tag_size, board_size, texture_region, centres) x 0.9
  python3 -c "import re,sys; t=open(sys.argv[1]).read(); open(sys.argv[2],'w').write(re.sub(r'-?\d+\.\d+', lambda m: repr(round(float(m.group(0))*0.9, 6)), t))" \
    "$scan/board.yaml" "$work/board.yaml"
  grep -q "tag_size: 0.045" "$work/board.yaml" || fail "the scaled board file: $(head -3 "$work/board.yaml")"
  expect_error "the board file's sizes look 0.90 times those of the printed board" \
    "$keypose" label detect --scan "$scan" --board "$work/board.yaml" --out "$work/labels" --quiet
  grep -qF "by 1.11, or print it again at 100 %" "$work/err" || fail "no factor: $(cat "$work/err")"
  [ -e "$work/labels/detect.json" ] && fail "a refused scan wrote detect.json"
  ;;
truncated_png)  # data inspect names a cut-short image (it said problems: [])
  mkdir -p "$work/seq/bottle_0" && cp -r "$frame" "$work/seq/bottle_0/"
  f=$work/seq/bottle_0/texture_5_pose_0/000002_R.png
  head -c 5000 "$frame/000002_R.png" >"$f"
  "$keypose" data inspect "$work/seq" --json >"$work/out" 2>"$work/err" || fail "data inspect: $(cat "$work/err")"
  python3 -c "import json,sys; p=json.load(open(sys.argv[1]))['problems']; sys.exit(0 if any(sys.argv[2] in x and 'cut short' in x for x in p) else 1)" \
    "$work/out" "$f" || fail "no problem named for $f: $(grep -A3 problems "$work/out")"
  ;;
labels_as_camera)  # a frame's labels given as --camera: the right file named, no protobuf jargon
  expect_error "000001_L.pbtxt is a frame's labels (NNNNNN_L.pbtxt, KeyTargets), not the camera: give the sequence's data_params.pbtxt ($frame/data_params.pbtxt)" \
    "$keypose" predict --model "$model" --left "$frame/000001_L.png" --right "$frame/000001_R.png" \
    --camera "$frame/000001_L.pbtxt" --box 380,380,80,120
  ;;
object_name)  # a labelled sequence is named after its object, not after the labels folder
  "$keypose" label run --scan "$scan" --out "$work/labels_mine" --clicks "$scan/clicks.json" --quiet >/dev/null 2>"$work/err" ||
    fail "label run: $(tail -3 "$work/err")"
  "$keypose" data inspect "$work/labels_mine/sequence" --json >"$work/out" || fail "data inspect"
  grep -q "\"object\": \"$(basename "$scan")\"" "$work/out" || fail "object: $(grep '"object"' "$work/out")"
  "$keypose" label propagate --scan "$scan" --out "$work/labels_mine" --clicks "$scan/clicks.json" --object mug \
    --overwrite >/dev/null 2>&1 || fail "propagate --object"
  "$keypose" data inspect "$work/labels_mine/sequence" --json | grep -q '"object": "mug"' || fail "--object mug not used"
  ;;
bop_camera_size)  # a scene of another image size is refused, the dataset's camera.json left alone
  "$keypose" label run --scan "$scan" --out "$work/labels" --clicks "$scan/clicks.json" --quiet >/dev/null 2>&1 || fail "label run"
  "$keypose" label export-bop --sequence "$work/labels/sequence" --cad "$scan/object.obj" --out "$work/bop" >/dev/null ||
    fail "export-bop"
  sed -i 's/"width": [0-9]*/"width": 640/' "$work/bop/camera.json"
  cp "$work/bop/camera.json" "$work/camera.before"
  expect_error "camera.json describes 640x" \
    "$keypose" label export-bop --sequence "$work/labels/sequence" --cad "$scan/object.obj" --out "$work/bop" --scene-id 2
  grep -qF "a BOP dataset has one image size: export into another --out" "$work/err" || fail "message: $(cat "$work/err")"
  cmp -s "$work/bop/camera.json" "$work/camera.before" || fail "camera.json was rewritten"
  [ -e "$work/bop/test/000002" ] && fail "the refused scene was written"
  ;;
*) fail "unknown case" ;;
esac
echo "new-user case $case_name: as the issue asks"
