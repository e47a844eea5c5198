#!/usr/bin/env bash
# The test command: installs what is missing, builds (Release), runs the whole suite on the
# Vulkan device the engine picks (lavapipe on a machine without a GPU). Extra arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cd build
ctest --output-on-failure -j"$(nproc)" "$@"
