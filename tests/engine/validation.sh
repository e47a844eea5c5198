#!/usr/bin/env bash
# The engine suite under the Khronos validation layer with synchronization validation: fails on
# any message the layer prints (and when the layer is missing or does not load). It checks API use
# (commands, barriers between transfers, lifetimes); what the shaders touch through device
# addresses it cannot see: the race check covers that (engine.race_and_discrete).
# Positive control: with Stream::barrier() a no-op it reports 47 SYNC-HAZARD-WRITE-AFTER-WRITE
# messages on the tensor, pointwise and conv2d suites.
#   validation.sh ENGINE_TESTS [GTEST_ARGS...]
set -uo pipefail
tests=$1
shift
layer=/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json
[ -e "$layer" ] || { echo "FAILED: $layer is missing (apt-get install vulkan-validationlayers)"; exit 1; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT
VK_INSTANCE_LAYERS=VK_LAYER_KHRONOS_validation \
VK_LAYER_ENABLES=VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT \
VK_LOADER_DEBUG=layer "$tests" "$@" >"$log" 2>&1
rc=$?
grep -q 'Insert instance layer "VK_LAYER_KHRONOS_validation"' "$log" || {
  echo "FAILED: the validation layer did not load"; tail -20 "$log"; exit 1; }
messages=$(grep -cE "Validation (Error|Warning|Performance Warning)|VUID-|SYNC-HAZARD" "$log")
if [ "$messages" != 0 ]; then
  echo "FAILED: $messages validation message(s):"
  grep -E "Validation (Error|Warning|Performance Warning)|VUID-|SYNC-HAZARD" "$log" | cut -c1-400 | sort | uniq -c | head -20
  exit 1
fi
[ $rc = 0 ] || { echo "FAILED: the suite exited with $rc"; grep -E "^\[  FAILED|RUN" "$log" | tail -5; exit 1; }
echo "validation: 0 messages over $(grep -c '^\[       OK' "$log") tests"
