#!/usr/bin/env bash
# Installs the Debian 12 packages the project needs (only what is missing), then configures and
# builds a Release tree in build/. Idempotent: a second run installs nothing and rebuilds
# incrementally. Usage: scripts/setup.sh [--no-build | --sanitize | --sanitize-subset]
#   --sanitize: the checked build instead, in build-asan/ (clang, ASan + UBSan, the fuzz targets)
#   --sanitize-subset: the part of it that CI runs (the tool, the readers', synth's and labeling's
#                      suites, the fuzz targets; the ray tracer uninstrumented, see synth/CMakeLists.txt)
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  # The compiler cache (cmake/CompilerCache.cmake): a fresh clone rebuilds from the machine's cache.
  ccache
  libvulkan-dev mesa-vulkan-drivers vulkan-tools glslang-tools spirv-tools
  # The Khronos validation layer (with synchronization validation) that engine.validation runs under.
  vulkan-validationlayers
  libeigen3-dev libopencv-dev libopencv-contrib-dev libapriltag-dev libceres-dev
  libprotobuf-dev protobuf-compiler libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev clang-format
  libcpp-httplib-dev
  # ONNX export (its compiled protobuf schema) and the checker its test runs; the test's
  # independent runtime is onnxruntime-node from npm (below).
  libonnx-dev python3-onnx
  # The labeling page's browser tests: headless Chromium driven through WebDriver.
  chromium chromium-driver python3-selenium fonts-liberation
  # Data-parallel training (keypose train under mpirun) and its test.
  libopenmpi-dev openmpi-bin
  # The Python module (python/: import keypose), its tests, and the example's drawing.
  python3-dev pybind11-dev python3-numpy python3-pytest python3-opencv
)
MODE="${1:-}"
# The checked build's compiler and its sanitizer and libFuzzer runtimes.
[[ "$MODE" == --sanitize* ]] && PACKAGES+=(clang libclang-rt-14-dev)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# Node.js and npm (the machine's own where it has them, else Debian's), and onnxruntime-node, the
# ONNX runtime the export test checks against (its CPU runtime ships in the npm package, so no
# install script is needed or run).
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "setup: installing nodejs npm"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends nodejs npm
fi
ORT_DIR=build/onnxruntime-node
if [ ! -f "$ORT_DIR/node_modules/onnxruntime-node/package.json" ]; then
  echo "setup: npm install onnxruntime-node into $ORT_DIR"
  mkdir -p "$ORT_DIR"
  npm install --prefix "$ORT_DIR" --ignore-scripts --no-audit --no-fund --silent onnxruntime-node@1.30.0
fi

[ "$MODE" = "--no-build" ] && exit 0

JOBS=$(nproc)
# sanitize_build ON|OFF [TARGET...]: configures build-asan/ (the ray tracer instrumented or not)
# and builds the targets (all without any).
sanitize_build() {
  CXX=clang++ CC=clang cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKEYPOSE_FUZZ=ON \
    -DKEYPOSE_SANITIZE_RENDERER="$1" >/dev/null
  shift
  if (($#)); then cmake --build build-asan -j"$JOBS" --target "$@"; else cmake --build build-asan -j"$JOBS"; fi
}
case "$MODE" in
  --sanitize) sanitize_build ON && exit 0 ;;
  --sanitize-subset)
    sanitize_build OFF keypose core_tests keypose_data_tests keypose_model_tests synth_tests labeling_tests \
      fuzz_targets && exit 0 ;;
esac
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$JOBS"
