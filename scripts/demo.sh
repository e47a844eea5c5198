#!/usr/bin/env bash
# The README's first command: installs what is missing, builds, then runs the whole product on
# data it makes itself (keypose demo): a synthetic glass-bottle scan is rendered and labelled from
# simulated clicks, a training corpus of bottles on many textures is rendered, the CPU recipe is
# trained on it and evaluated and drawn on a held-out texture and a held-out bottle, against the
# predict-the-mean baseline. Everything lands in demo/ (or --out); a second run reuses the
# finished steps. Extra arguments go to `keypose demo` (--help lists them: --steps, --textures,
# --instances, --fresh, --json, ...).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
echo
build/apps/keypose devices
exec build/apps/keypose demo --out demo/ "$@"
