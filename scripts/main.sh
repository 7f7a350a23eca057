#!/usr/bin/env bash
# The main job: install what is missing, build the quadgnc program alone in
# build/ (no tests, benchmarks or Python module; scripts/test.sh adds them to
# the same build), and fly the thesis scenario, writing its log, summary and
# report to out/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
QUADGNC_BUILD_TARGET=quadgnc_cli "$root/scripts/build.sh" "$root/build" \
  -DQUADGNC_BUILD_TESTS=OFF -DQUADGNC_BUILD_BENCH=OFF -DQUADGNC_BUILD_PYTHON=OFF
scenario="${1:-$root/scenarios/thesis-tbvp.toml}"
name="$(basename "$scenario" .toml)"
"$root/build/apps/quadgnc/quadgnc" run "$scenario" --out "$root/out/$name"
