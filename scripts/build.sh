#!/usr/bin/env bash
# Configures and builds quadgnc. Usage: scripts/build.sh [BUILD_DIR] [extra cmake args]
# QUADGNC_BUILD_TARGET=T builds only target T (and what it links).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${1:-$root/build}"
shift || true
target=()
if [ -n "${QUADGNC_BUILD_TARGET:-}" ]; then target=(--target "$QUADGNC_BUILD_TARGET"); fi
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE="${QUADGNC_BUILD_TYPE:-Release}" "$@" >/dev/null
cmake --build "$build_dir" -j "$(nproc)" "${target[@]}"
