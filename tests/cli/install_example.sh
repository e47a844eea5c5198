#!/usr/bin/env bash
# The installed package as a program of one's own uses it (issue 20): cmake --install to a
# temporary prefix, examples/predict_pair configured and built against that prefix alone, run on
# the sample frame; its keypoints and pose must be those of `keypose predict` (the installed tool).
#   install_example.sh BUILD_DIR SOURCE_DIR MODEL FRAME_DIR CAD WORK_DIR
set -euo pipefail
build=$1 src=$2 model=$3 frame=$4 cad=$5 work=$6
rm -rf "$work"
mkdir -p "$work"
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >"$work/install.log"
for f in bin/keypose include/keypose/keypose/predictor.h include/keypose/keypose/proto/tod.pb.h \
  lib/cmake/KeyPose/KeyPoseConfig.cmake lib/cmake/KeyPose/KeyPoseConfigVersion.cmake \
  share/keypose/configs/small_cpu.yaml share/keypose/tod_sample/bottle_0; do
  [ -e "$prefix/$f" ] || { echo "not installed: $f"; exit 1; }
done
[ ! -e "$prefix/include/keypose/engine/ref" ] || { echo "the test-only CPU references were installed"; exit 1; }
version=$("$prefix/bin/keypose" --version)
echo "installed: $version"
# The example sees the prefix only (no build tree, no source includes).
cmake -S "$src/examples/predict_pair" -B "$work/example" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release \
  >"$work/configure.log" || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/example" -j"$(nproc)" >"$work/build.log" || { cat "$work/build.log"; exit 1; }
left=$frame/000001_L.png right=$frame/000001_R.png camera=$frame/data_params.pbtxt
"$work/example/predict_pair" "$model" "$left" "$right" "$camera" 420 440 "$cad" >"$work/example.txt"
cat "$work/example.txt"
"$prefix/bin/keypose" predict --model "$model" --left "$left" --right "$right" --camera "$camera" \
  --center 420,440 --cad "$cad" --out "$work/tool.json" >/dev/null
python3 - "$work/example.txt" "$work/tool.json" "${version#keypose }" <<'PY'
import json, sys
lines = open(sys.argv[1]).read().splitlines()
tool = json.load(open(sys.argv[2]))
assert lines[0].startswith("KeyPose " + sys.argv[3] + " "), f"the example reports {lines[0]!r}"
rows = [l.split() for l in lines[1:] if not l.startswith("pose")]
assert len(rows) == len(tool["keypoints"]) > 0, (rows, tool["keypoints"])
worst = 0.0
def diff(a, b):  # relative to the value (the example prints 9 significant digits)
    return abs(a - b) / max(1.0, abs(b))
for row, k in zip(rows, tool["keypoints"]):
    got = [float(v) for v in row[1:7]]
    want = k["uvd"] + k["xyz"]
    worst = max(worst, max(diff(a, b) for a, b in zip(got, want)))
    if "spread_px" in k:
        worst = max(worst, diff(float(row[7]), k["spread_px"]))
pose = [l for l in lines if l.startswith("pose")]
t = [float(v) for v in pose[0].split()[2:5]]
m = tool["pose"]["object_to_camera"]
worst = max(worst, max(diff(a, b) for a, b in zip(t, [m[3], m[7], m[11]])))
assert worst < 1e-6, f"the example and keypose predict differ by {worst}"
print(f"the installed example's keypoints and pose equal keypose predict's (largest relative difference {worst:.1e})")
PY
