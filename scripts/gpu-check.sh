#!/usr/bin/env bash
# The GPU check, for a machine with an NVIDIA GPU and no package access. Prepare .gpu/ here first
# with scripts/gpu-pack.sh and carry it with the tree. Then on the GPU machine:
#   1. installs the carried Vulkan loader if the machine has none,
#   2. runs the engine's op tests (every kernel against its CPU reference) on the GPU,
#   3. runs the model bench at 48 and 64 channels, batch 1 (inference) and 32 (inference and
#      training), and prints one table. Under 8 minutes on an H100-class card.
# Logs and JSON go to $OUT (or gpu-check/) as well. --quick: batch 1 and 2 only (a dry run on
# lavapipe to check the script itself).
set -uo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
out="${OUT:-gpu-check}"
mkdir -p "$out"
[ -x .gpu/bin/keypose-bench ] || { echo "gpu-check: .gpu/ is missing: run scripts/gpu-pack.sh first and carry .gpu"; exit 1; }

if ! ldconfig -p 2>/dev/null | grep -q libvulkan.so.1; then
  for f in .gpu/deb/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
nv_icd=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -f "$nv_icd" ] && ! ls /usr/share/vulkan/icd.d/nvidia* /etc/vulkan/icd.d/nvidia* >/dev/null 2>&1; then
  export VK_DRIVER_FILES="$nv_icd"
fi
export LD_LIBRARY_PATH="$PWD/.gpu/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export KEYPOSE_CACHE_DIR="$out/cache"
bench=.gpu/bin/keypose-bench

step() { echo; echo "== $* =="; }
step "Vulkan devices"
$bench devices | tee "$out/devices.txt" || { echo "gpu-check: no Vulkan device (see above)"; exit 1; }

step "engine op tests on the device (CPU references)"
tests_status=0
KEYPOSE_POISON=1 timeout 240 .gpu/bin/engine_tests --gtest_brief=1 >"$out/engine_tests.log" 2>&1 || tests_status=$?
tail -5 "$out/engine_tests.log"
[ $tests_status -eq 0 ] && echo "engine tests: passed" || echo "engine tests: FAILED ($tests_status), log $out/engine_tests.log"

big=32
[ $quick -eq 1 ] && big=2
rows=()
for ch in 48 64; do
  for b in 1 $big; do
    args=(bench model --channels "$ch" --batch "$b" --reps 5 --json)
    [ "$b" -gt 1 ] && args+=(--train)
    step "keypose-bench ${args[*]}"
    if timeout 150 $bench "${args[@]}" >"$out/model-$ch-$b.json" 2>"$out/model-$ch-$b.log"; then
      rows+=("$out/model-$ch-$b.json")
      echo "ok"
    else
      echo "FAILED, log $out/model-$ch-$b.log"; tail -3 "$out/model-$ch-$b.log"
    fi
  done
done

step "summary"
python3 - "${rows[@]}" <<'PY' | tee "$out/table.md"
import json, sys
rows = [json.load(open(p)) for p in sys.argv[1:]]
if rows:
    print(f"device: {rows[0]['device']}, FMA peak {rows[0]['fma_peak_gflops']:.0f} GFLOP/s\n")
print("| channels | batch | inference ms/sample | GFLOP/s | training samples/s | train peak MiB |")
print("| ---: | ---: | ---: | ---: | ---: | ---: |")
for r in rows:
    t = f"{r['train_samples_per_s']:.1f}" if 'train_samples_per_s' in r else "-"
    m = f"{r['train_peak_mib']:.0f}" if 'train_peak_mib' in r else "-"
    print(f"| {r['channels']} | {r['batch']} | {r['inference_ms_per_sample']:.3f} | {r['inference_gflops']:.0f} | {t} | {m} |")
PY
[ $tests_status -eq 0 ] && [ ${#rows[@]} -eq 4 ]
