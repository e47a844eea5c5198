#!/usr/bin/env bash
# Formats every tracked C++ file with the project's .clang-format, or with --check lists the
# files whose formatting differs and exits 1 (the test structure.format runs that).
#   scripts/format.sh [--check] [SOURCE_ROOT]
set -euo pipefail
check=0
if [ "${1:-}" = "--check" ]; then
  check=1
  shift
fi
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root"
command -v clang-format >/dev/null || { echo "format: clang-format is not installed (scripts/setup.sh installs it)" >&2; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' '*.h' 2>/dev/null || true)
# Outside a git checkout (or in an empty one) there is nothing to check, and saying "all 0 files
# match" would pass a check that looked at nothing.
if ((${#files[@]} == 0)); then
  echo "format: no tracked C++ files under $root (not a git checkout?); nothing was checked" >&2
  exit 1
fi
if ((check == 0)); then
  clang-format -i "${files[@]}"
  echo "format: ${#files[@]} files formatted"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if ((${#bad[@]})); then
  printf 'format: %s differs from .clang-format (run scripts/format.sh)\n' "${bad[@]}" >&2
  exit 1
fi
echo "format: all ${#files[@]} files match .clang-format"
