#!/usr/bin/env bash
# The forest campaign of docs/obstacles.md: scenarios/montecarlo-forest.toml,
# a new seeded forest per run (forest_seed) with the default dispersions.
# Every run must keep its clearance (no collision counted, at the physics
# rate) and the campaign must reach a success rate of 97 %.
# QUADGNC_FOREST_RUNS (default 200) sets the number of runs (the sanitizer
# suite flies fewer: scripts/test.sh --sanitize).
# Usage: bash forest_campaign.sh <quadgnc-binary> <repo-root>
set -euo pipefail
bin="$1"
root="$2"
runs="${QUADGNC_FOREST_RUNS:-200}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin" montecarlo "$root/scenarios/montecarlo-forest.toml" --runs "$runs" --out "$tmp/mc" --quiet
/usr/bin/python3 - "$tmp/mc" "$runs" <<'PY'
import csv, json, sys
out, runs = sys.argv[1], int(sys.argv[2])
s = json.load(open(f"{out}/summary.json"))
assert s["runs"] == runs, s["runs"]
assert "no collision" in s["success_criterion"], s["success_criterion"]
assert s["verdicts"]["collided"] == 0, s["verdicts"]
rate = s["success_rate"]
print(f"forest campaign: {s['successes']}/{runs} ({100 * rate:.1f} %), verdicts {s['verdicts']}")
assert rate >= 0.97, f"success rate {rate} below 0.97"
rows = list(csv.DictReader(line for line in open(f"{out}/runs.csv") if not line.startswith("#")))
assert len(rows) == runs
PY
