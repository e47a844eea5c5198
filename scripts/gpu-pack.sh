#!/usr/bin/env bash
# Prepares .gpu/ for scripts/gpu-check.sh on a GPU machine that has no package access: builds
# here, then copies the two test/bench binaries, the few libraries they need beyond glibc and the
# Vulkan loader's Debian package into .gpu/ (ignored by git; carry it with the tree).
# Usage: scripts/gpu-pack.sh   (about 5 MB; x86-64 only)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
rm -rf .gpu.tmp && mkdir -p .gpu.tmp/bin .gpu.tmp/lib .gpu.tmp/deb
cp build/apps/keypose-bench build/tests/engine/engine_tests .gpu.tmp/bin/
# Everything ldd resolves except glibc itself and the Vulkan loader (that one comes as a package,
# so the machine's own ICD files are found the usual way).
for bin in .gpu.tmp/bin/*; do
  ldd "$bin" | awk '/=> \// {print $3}'
done | sort -u | grep -vE '/(libc|libm|libdl|libpthread|librt|ld-linux[^/]*|libvulkan)\.so' |
  while read -r lib; do cp -L "$lib" .gpu.tmp/lib/; done
(cd .gpu.tmp/deb && apt-get download libvulkan1 >/dev/null)
rm -rf .gpu && mv .gpu.tmp .gpu
echo "gpu-pack: .gpu/ ready ($(du -sh .gpu | cut -f1)): carry .gpu and run scripts/gpu-check.sh there"
