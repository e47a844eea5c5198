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
# The Python module's package where the build has the module (python/CMakeLists.txt: pybind11-dev).
python_deb=$(ls "$work"/out/python3-keypose_"$version"_*.deb 2>/dev/null || true)
if grep -q 'CPACK_COMPONENTS_ALL ".*python' "$build/CPackConfig.cmake" && [ -z "$python_deb" ]; then
  echo "the build has the Python module but cpack made no python3-keypose package"; exit 1
fi
for deb in "$tool" "$dev" $python_deb; do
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
if [ -n "$python_deb" ]; then
  depends=$(dpkg-deb -f "$python_deb" Depends)
  for need in "python3 (>= 3." "python3 (<< 3." python3-numpy libvulkan1 libopencv-core mesa-vulkan-drivers; do
    grep -qF "$need" <<<"$depends" || { echo "python3-keypose does not declare $need: $depends"; exit 1; }
  done
  files=$(dpkg-deb -c "$python_deb")
  for f in _keypose.cpython- __init__.py __init__.pyi py.typed; do
    grep -q "./usr/lib/python3/dist-packages/keypose/$f" <<<"$files" || { echo "no keypose/$f in $python_deb"; exit 1; }
  done
  # Unpacked alone (no build tree on the path), the module imports and lists the devices.
  dpkg-deb -x "$python_deb" "$work/python_root"
  (cd "$work" && PYTHONPATH="$work/python_root/usr/lib/python3/dist-packages" /usr/bin/python3 -c \
    "import keypose, sys; assert keypose.__file__.startswith(sys.argv[1]), keypose.__file__; assert keypose.__version__ == sys.argv[2]; print(keypose.devices())" \
    "$work/python_root" "$version") || { echo "the packaged module does not import"; exit 1; }
  echo "package python3-keypose $version: dependencies declared, files in place, the module imports"
fi
echo "packages keypose and keypose-dev $version: dependencies declared, files in place, the tool runs"
