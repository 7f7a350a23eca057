#!/usr/bin/env bash
# The main job: install what is missing, build, and fly the thesis scenario,
# writing its log, summary and report to out/.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" "$root/build"
scenario="${1:-$root/scenarios/thesis-tbvp.toml}"
name="$(basename "$scenario" .toml)"
"$root/build/apps/quadgnc/quadgnc" run "$scenario" --out "$root/out/$name"
