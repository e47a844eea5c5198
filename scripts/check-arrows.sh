#!/usr/bin/env bash
# Checks every project #include against the arrows of DESIGN.md ("may depend on"): prints each
# include that breaks one, as file:line, and exits 1 if there is any. The build enforces the same
# through per-library include roots (cmake/IncludeRoots.cmake); this check also covers headers
# that no source happens to include, and says which arrow an include breaks.
#   scripts/check-arrows.sh [SOURCE_ROOT]
set -euo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
cd "$root"

# Folder (as the include path begins) -> what it may include. keypose/data is the data layer
# that labeling and synth build on, so it must not reach the engine either.
allowed_for() {
  case "$1" in
    core/*) echo "core" ;;
    engine/*) echo "core engine" ;;
    tags/*) echo "core tags" ;;
    keypose/data/* | keypose/proto/*) echo "core tags keypose/data keypose/proto" ;;
    keypose/*) echo "core engine tags keypose" ;;
    labeling/*) echo "core tags keypose/data keypose/proto labeling" ;;
    synth/*) echo "core tags keypose/data keypose/proto synth" ;;
    apps/*) echo "core engine tags keypose labeling synth apps shaders" ;;
    python/*) echo "core engine tags keypose python" ;;  # the module: prediction and the data, never the tool
    *) echo "" ;;
  esac
}

status=0
while IFS= read -r file; do
  allowed="$(allowed_for "$file")"
  while IFS=: read -r line target; do
    ok=0
    for a in $allowed; do
      if [[ "$target" == "$a"/* ]]; then ok=1; break; fi
    done
    if [[ $ok -eq 0 ]]; then
      echo "$file:$line: includes \"$target\", but ${file%%/*}/ may include only: $allowed (DESIGN.md, Layout)"
      status=1
    fi
  done < <(grep -n -o -E '^#include "[^"]+"' "$file" | sed -E 's/^([0-9]+):#include "([^"]+)"/\1:\2/' |
           grep -E ':(core|engine|tags|keypose|labeling|synth|apps|shaders|python|tests)/' || true)
done < <(find core engine tags keypose labeling synth apps python -name '*.h' -o -name '*.cpp' | sort)
if [[ $status -eq 0 ]]; then echo "every include follows the arrows of DESIGN.md"; fi
exit $status
