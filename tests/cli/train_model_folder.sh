#!/usr/bin/env bash
# What `keypose train` does to its --out folder (issue 33):
#  1. a folder holding a trained model, without --resume or --overwrite: refused (exit 1, the
#     message naming the folder, the step and both ways on) and every file left as it was
#     (names, sizes, contents, modification times);
#  2. --resume and --overwrite together: refused;
#  3. --overwrite: replaced, the old best/ gone with it;
#  4. a run that fails before training (data that is not a TOD tree) into a new folder leaves
#     no folder behind, and into an existing one no .lock.
#   train_model_folder.sh KEYPOSE TINY_CONFIG DATA MODEL WORK
set -uo pipefail
keypose=$1 config=$2 data=$3 model=$4 work=$5
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAILED: $*"; exit 1; }
snapshot() { (cd "$1" && find . -printf '%p %s %T@\n' | sort && find . -type f -exec md5sum {} + | sort); }

cp -a "$model" "$work/copy"
mkdir -p "$work/copy/best" && cp -a "$model"/model.* "$work/copy/best/"  # a best/ to lose
before=$(snapshot "$work/copy")
"$keypose" train --config "$config" --data "$data" --out "$work/copy" --steps 2 --no-tune --quiet 2>"$work/err" &&
  fail "train into a model folder was not refused"
grep -q "$work/copy already holds a model (a checkpoint at step [0-9]*): .*Give --resume to continue it, --overwrite to replace it, or another --out" "$work/err" ||
  fail "the message: $(cat "$work/err")"
[ "$(snapshot "$work/copy")" = "$before" ] || fail "the refused run changed the folder"

"$keypose" train --config "$config" --data "$data" --out "$work/copy" --resume --overwrite --no-tune --quiet 2>"$work/err" &&
  fail "--resume with --overwrite was not refused"
grep -q "give one of them" "$work/err" || fail "the message: $(cat "$work/err")"
[ "$(snapshot "$work/copy")" = "$before" ] || fail "the refused --resume --overwrite changed the folder"

"$keypose" train --config "$config" --data "$data" --out "$work/copy" --steps 2 --no-tune --quiet --overwrite ||
  fail "--overwrite did not train"
[ -d "$work/copy/best" ] && fail "--overwrite kept the old best/"
grep -q '"step": 2' "$work/copy/model.json" || fail "the new checkpoint is not at step 2"
[ -e "$work/copy/.lock" ] && fail "a finished run left .lock"

"$keypose" train --config "$config" --data "$work" --out "$work/new" --no-tune --quiet 2>/dev/null &&
  fail "training on a folder without TOD data succeeded"
[ -e "$work/new" ] && fail "a failed run into a new folder left $(ls -A "$work/new")"
mkdir "$work/existing"
"$keypose" train --config "$config" --data "$work/existing" --out "$work/existing" --no-tune --quiet 2>/dev/null &&
  fail "training on an empty folder succeeded"
[ -d "$work/existing" ] && [ -z "$(ls -A "$work/existing")" ] || fail "a failed run changed an existing folder"
echo "train refuses a model folder and leaves nothing behind"
