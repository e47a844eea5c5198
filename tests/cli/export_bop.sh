#!/usr/bin/env bash
# keypose label export-bop (issue 20): a labelled sequence exported as a BOP scene and checked
# field by field (tests/labeling/check_bop.py); an existing scene is refused without --overwrite,
# and a second scene keeps the first and the model table.
#   export_bop.sh KEYPOSE SEQUENCE CAD CHECKER WORK [DEPTH_PNG FRAME_ID]
set -euo pipefail
keypose=$1 seq=$2 cad=$3 checker=$4 work=$5
depth_png=${6:-} frame=${7:-}
depth_arg=()  # the frame that must have depth, with the source its values must equal
[ -n "$depth_png" ] && depth_arg=("$frame=$depth_png")
rm -rf "$work"
mkdir -p "$work"
args=(label export-bop --sequence "$seq" --cad "$cad" --out "$work/bop")
if [ -n "$depth_png" ]; then
  mkdir -p "$work/depth"
  cp "$depth_png" "$work/depth/$frame.png"
  args+=(--depth-dir "$work/depth")
fi
"$keypose" "${args[@]}"
/usr/bin/python3 "$checker" "$work/bop" test 1 "$seq" "$cad" "${depth_arg[@]}"
if "$keypose" "${args[@]}" 2>"$work/again.err"; then
  echo "a second export over scene 000001 was not refused"
  exit 1
fi
grep -q "000001 exists; give another --scene-id, or --overwrite" "$work/again.err" || { cat "$work/again.err"; exit 1; }
"$keypose" "${args[@]}" --scene-id 2 >/dev/null
/usr/bin/python3 "$checker" "$work/bop" test 2 "$seq" "$cad" "${depth_arg[@]}" >/dev/null
[ -d "$work/bop/test/000001" ] || { echo "scene 000001 went missing"; exit 1; }
ls -a "$work/bop/test" | grep -q partial && { echo "a staging folder was left behind"; exit 1; }
echo "the BOP export passes the field-by-field check"
