#!/usr/bin/env bash
# keypose export-onnx checked by an independent runtime (issue 20): for every fusion (early, mono,
# late) and both heads, a tiny model trained two steps on the real sample, exported, checked by
# ONNX's own checker (python3-onnx, full shape inference), and run by onnxruntime (npm's
# onnxruntime-node, CPU) on the crops `keypose predict --save-tensors` gave the network; its uvd
# must be keypose's to 2e-6 (observed: 2-4e-7), and two crops' outputs further apart than 100
# times that. Mutation: the exported batch norms' epsilon x30 fails here (it passed at 1e-4).
#   onnx_export.sh KEYPOSE TINY_CONFIG SAMPLE RUN_ONNX_JS ORT_DIR WORK_DIR
set -euo pipefail
keypose=$1 tiny=$2 sample=$3 runner=$4 ort=$5 work=$6
[ -f "$ort/node_modules/onnxruntime-node/package.json" ] ||
  { echo "onnxruntime-node is not in $ort (scripts/setup.sh installs it from npm)"; exit 1; }
rm -rf "$work"
mkdir -p "$work"
for variant in early:integral early:regression mono:integral mono:regression late:integral late:regression; do
  fusion=${variant%%:*} head=${variant##*:}
  name=${fusion}_${head}
  stereo=True late=False
  [ "$fusion" = mono ] && stereo=False
  [ "$fusion" = late ] && late=True
  regress=False
  [ "$head" = regression ] && regress=True
  cat >"$work/$name.yaml" <<YAML
default_file: $tiny
steps: 2
model_params:
  use_stereo: $stereo
  late_fusion: $late
  use_regress: $regress
  head_init: 1  # full-size output weights: the outputs then vary with the input as much as they can
YAML
  "$keypose" train --config "$work/$name.yaml" --data "$sample" --out "$work/$name" --no-tune --quiet >/dev/null
  "$keypose" predict --model "$work/$name" --data "$sample" --quiet --save-tensors "$work/$name.tensors" >/dev/null
  "$keypose" export-onnx --model "$work/$name" --out "$work/$name.onnx"
  /usr/bin/python3 -c "import onnx, sys; onnx.checker.check_model(onnx.load(sys.argv[1]), full_check=True)" \
    "$work/$name.onnx"
  node "$runner" "$ort/node_modules" "$work/$name.onnx" "$work/$name.tensors" 2e-6
done
echo "every exported variant runs in onnxruntime as in keypose"
