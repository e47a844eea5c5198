#!/usr/bin/env bash
# The Debian packages of `cpack -G DEB` (issue 20). No clean chroot or container can be made here,
# so they are unpacked and read: names, version, the declared dependencies (each one a Debian 12
# package this machine knows), the files, and the unpacked tool runs.
#   debian_package.sh BUILD_DIR WORK_DIR VERSION
set -euo pipefail
build=$1 work=$2 version=$3
rm -rf "$work"
mkdir -p "$work"
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/out" >"$work/cpack.log") ||
  { cat "$work/cpack.log"; exit 1; }
tool=$(ls "$work"/out/keypose_"$version"_*.deb) dev=$(ls "$work"/out/keypose-dev_"$version"_*.deb)
for deb in "$tool" "$dev"; do
  echo "$(basename "$deb"): Depends: $(dpkg-deb -f "$deb" Depends)"
  [ "$(dpkg-deb -f "$deb" Version)" = "$version" ] || { echo "$deb: version is not $version"; exit 1; }
  # Every alternative of every dependency must be a package Debian has (apt's cache knows it).
  dpkg-deb -f "$deb" Depends | tr ',' '\n' | tr '|' '\n' | sed 's/(.*)//; s/ //g' | grep -v '^$' | while read -r p; do
    [ "$p" = keypose ] && continue
    [ "$p" = vulkan-icd ] && continue  # a virtual package (mesa-vulkan-drivers provides it)
    apt-cache show "$p" >/dev/null 2>&1 || dpkg-query -W "$p" >/dev/null 2>&1 ||
      { echo "$deb depends on $p, which no Debian package is"; exit 1; }
  done
done
depends=$(dpkg-deb -f "$tool" Depends)
for need in libvulkan1 libopencv-imgcodecs mesa-vulkan-drivers libprotobuf; do
  grep -q "$need" <<<"$depends" || { echo "keypose does not declare $need: $depends"; exit 1; }
done
dpkg-deb -f "$dev" Depends | grep -q "keypose (= $version)" || { echo "keypose-dev does not depend on keypose $version"; exit 1; }
tool_files=$(dpkg-deb -c "$tool") dev_files=$(dpkg-deb -c "$dev")
grep -q './usr/bin/keypose$' <<<"$tool_files" || { echo "no /usr/bin/keypose in $tool"; exit 1; }
grep -q './usr/share/keypose/configs/small_cpu.yaml$' <<<"$tool_files" || { echo "no configs in $tool"; exit 1; }
grep -q './usr/include/keypose/keypose/predictor.h$' <<<"$dev_files" || { echo "no predictor.h in $dev"; exit 1; }
grep -q './usr/lib/cmake/KeyPose/KeyPoseConfig.cmake$' <<<"$dev_files" || { echo "no package config in $dev"; exit 1; }
grep -q './usr/lib/libkeypose_model.a$' <<<"$dev_files" || { echo "no libkeypose_model.a in $dev"; exit 1; }
dpkg-deb -x "$tool" "$work/root"
"$work/root/usr/bin/keypose" --version | grep -qx "keypose $version" || { echo "the packaged tool's --version"; exit 1; }
echo "packages keypose and keypose-dev $version: dependencies declared, files in place, the tool runs"
