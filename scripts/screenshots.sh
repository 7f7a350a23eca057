#!/usr/bin/env bash
# Regenerates the report screenshots of the docs with headless Chromium
# (Debian's `chromium`; nothing is loaded from the network: the pages embed
# their scripts): docs/report-screenshot.png, the flight report of
# scenarios/obstacle-pillar.toml, and docs/compare-screenshot.png, its
# `quadgnc compare` page (the polynomial hits the pillar).
#
#   scripts/screenshots.sh [BINARY]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${1:-$root/build/apps/quadgnc/quadgnc}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin" run "$root/scenarios/obstacle-pillar.toml" --out "$work/run" >/dev/null
"$bin" compare "$root/scenarios/obstacle-pillar.toml" --out "$work/cmp" >/dev/null
shot() {  # page png height
  chromium --headless --no-sandbox --disable-gpu --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run --user-data-dir="$work/profile" \
    --hide-scrollbars --window-size="1400,$3" --virtual-time-budget=8000 \
    --screenshot="$2" "file://$1" >/dev/null 2>&1
  test -s "$2"
}
shot "$work/run/report.html" "$root/docs/report-screenshot.png" 1800
shot "$work/cmp/report.html" "$root/docs/compare-screenshot.png" 1800
echo "screenshots: wrote docs/report-screenshot.png, docs/compare-screenshot.png"
