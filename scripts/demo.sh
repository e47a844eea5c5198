#!/usr/bin/env bash
# The README's first command. Installs what is missing and builds, then shows what the product
# does today on this machine: the Vulkan devices it sees and the engine's kernels measured
# against the device's own FMA peak. (The full synthetic scan -> label -> train -> predict demo
# is built on top of the engine by the data, model and labeling parts as they land.)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
echo
echo "== Vulkan devices =="
build/apps/keypose devices
echo
echo "== Engine kernels on the reference layer (64 -> 64 channels, 180x120, dilation 4) =="
build/apps/keypose bench ops
echo
echo "Run the test suite with ./scripts/test.sh; the tool is build/apps/keypose (--help lists subcommands)."
