#!/usr/bin/env bash
# quadgnc run with a starved solver (solver_max_iterations = 1): every solve
# stops at the iteration limit, the guidance brakes to hover instead of
# flying an unsolved plan, log.csv says why on each fallback sample, the
# summary counts the fallbacks and the vehicle never leaves the ground
# envelope. Usage: bash solver_trouble.sh <quadgnc-binary> <repo-root>
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/starved.toml" <<'TOML'
name = "starved"
[simulation]
duration_s = 5.0
[target]
position_m = [2, 1, 1]
departure_time_s = 0.5
arrival_time_s = 2.5
[guidance]
method = "tbvp"
preset = "thesis-tbvp"
solver_max_iterations = 1
# Some cold solves of this move have no active bound and would end at the
# unconstrained check (solved, 0 iterations): this test is about the iteration.
solver_unconstrained_check = false
[guidance.bounds]
accel_min_mps2 = -3.0
accel_max_mps2 = 3.0
accel_step_max_mps2 = 0.5  # feasible: only the iteration limit stops the solver
TOML
"$bin" run "$tmp/starved.toml" --out "$tmp/out" --quiet
python3 - "$tmp/out" <<'PY'
import csv, json, sys
d = sys.argv[1]
rows = list(csv.DictReader(l for l in open(d + "/log.csv") if not l.startswith("#")))
s = json.load(open(d + "/summary.json"))
fb = [r for r in rows if r["status"] == "fallback"]
assert fb, "expected fallback samples"
# The first solve stops at the iteration limit; later, still at rest with the
# arrival time fixed, the target also becomes truly unreachable in time.
assert fb[0]["fallback"] == "iteration_limit/brake_to_hover", fb[0]["fallback"]
assert {r["fallback"] for r in fb} <= {"iteration_limit/brake_to_hover",
                                       "infeasible/brake_to_hover"}, {r["fallback"] for r in fb}
assert all(r["fallback"] == "" for r in rows if r["status"] != "fallback")
assert s["fallbacks"] == len(fb), (s["fallbacks"], len(fb))
assert s["status"] == "fallback"
# Braking from rest: the commanded acceleration stays zero (no unsolved plan flown).
for r in fb:
    a = [float(r[f"a_ref_{x}_mps2"]) for x in "xyz"]
    assert max(abs(v) for v in a) < 1e-12, a
assert s["min_altitude_m"] >= 0.0
assert s["final_position_error_m"] > 1.0  # it did not fly to the target on garbage
PY
# Control experiment: the same flight with the default iteration limit plans
# and arrives without a fallback. No wall-clock budget here: under the
# sanitizers a solve can take longer than the 50 ms default budget, which
# would make this a test of the machine's speed.
sed -e 's/solver_max_iterations = 1/solver_max_iterations = 60\nupdate_budget_us = 0.0/' \
  "$tmp/starved.toml" > "$tmp/fed.toml"
"$bin" run "$tmp/fed.toml" --out "$tmp/fed" --quiet
python3 - "$tmp/fed/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["fallbacks"] == 0 and s["final_position_error_m"] < 0.1, s
PY
