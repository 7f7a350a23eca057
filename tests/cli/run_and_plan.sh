#!/usr/bin/env bash
# quadgnc run / plan on the shipped thesis scenario, and clear errors for bad ones.
set -euo pipefail
bin="$1"; root="$2"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# Capture first: `cmd | grep -q` under pipefail fails when grep exits early.
version="$("$bin" --version)"; help="$("$bin" --help)"
grep -q "quadgnc" <<< "$version" || fail "--version"
grep -q "run" <<< "$help" || fail "--help lists run"

"$bin" run "$root/scenarios/thesis-polynomial.toml" --out "$tmp/out" --quiet
[ -s "$tmp/out/log.csv" ] || fail "log.csv missing"
[ -s "$tmp/out/summary.json" ] || fail "summary.json missing"
for key in scenario method steps final_position_error_m max_tilt_deg max_thrust_n \
           max_rotor_force_n min_altitude_m max_bound_violation solve_time_us status; do
  grep -q "\"$key\"" "$tmp/out/summary.json" || fail "summary.json lacks $key"
done
header="$(awk '!/^#/ {print; exit}' "$tmp/out/log.csv")"
case "$header" in t_s,p_ref_x_m,*f4_n*solve_time_us*) ;; *) fail "log header: $header" ;; esac
rows=$(grep -vc '^#' "$tmp/out/log.csv")
[ "$rows" -eq 142 ] || fail "expected 141 samples + header, got $rows lines"

"$bin" plan "$root/scenarios/thesis-polynomial.toml" --json > "$tmp/plan.json"
grep -q '"method": "polynomial"' "$tmp/plan.json" || fail "plan method"
grep -q '"within_bounds"' "$tmp/plan.json" || fail "plan within_bounds"
grep -q '0.00588' "$tmp/plan.json" || fail "plan C4 = 0.00588"

"$bin" plan "$root/scenarios/thesis-tbvp.toml" --json > "$tmp/tbvp.json"
for key in method horizon status objective a0 accelerations positions max_tilt_deg solve_time_us iterations; do
  grep -q "\"$key\"" "$tmp/tbvp.json" || fail "tbvp plan lacks $key"
done
grep -q '"status": "solved"' "$tmp/tbvp.json" || fail "tbvp plan not solved"
grep -q '"horizon": 90' "$tmp/tbvp.json" || fail "tbvp horizon departure 3 s -> arrival 12 s = 90"

"$bin" run "$root/scenarios/thesis-tbvp.toml" --out "$tmp/tbvp" --quiet
grep -q '"infeasible_solves"' "$tmp/tbvp/summary.json" || fail "tbvp summary lacks infeasible_solves"
grep -q '"fallbacks"' "$tmp/tbvp/summary.json" || fail "tbvp summary lacks fallbacks"

check_error() {  # check_error NAME EXPECTED_TEXT  (scenario read from stdin)
  cat > "$tmp/$1.toml"
  if "$bin" run "$tmp/$1.toml" --out "$tmp/bad" > "$tmp/$1.out" 2> "$tmp/$1.err"; then
    fail "$1: exit 0"
  fi
  grep -q "$2" "$tmp/$1.err" || fail "$1: message lacks '$2': $(cat "$tmp/$1.err")"
}
check_error missing_target "target.position_m" <<'T'
[guidance]
method = "polynomial"
T
check_error negative_mass "vehicle.mass_kg: must be positive" <<'T'
[vehicle]
mass_kg = -1.0
[target]
position_m = [1, 1, 1]
T
check_error short_vector "initial.position_m: must be a 3-vector" <<'T'
[initial]
position_m = [0, 0]
[target]
position_m = [1, 1, 1]
T
check_error nan_value "target.position_m: element 1 must be finite" <<'T'
[target]
position_m = [1, nan, 1]
T
check_error unknown_key "guidance.metod: unknown key" <<'T'
[target]
position_m = [1, 1, 1]
[guidance]
metod = "polynomial"
T
check_error syntax "line 2" <<'T'
[target]
position_m = [1, 1, 1
T
if "$bin" run "$tmp/does-not-exist.toml" 2> "$tmp/nofile.err"; then fail "missing file: exit 0"; fi
grep -q "cannot open" "$tmp/nofile.err" || fail "missing file message"
echo "cli run/plan: ok"
