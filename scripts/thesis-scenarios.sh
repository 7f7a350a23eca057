#!/usr/bin/env bash
# Flies every shipped thesis scenario and the TBVP/tracking/polynomial
# comparison, printing one markdown row per scenario (the table of docs/thesis.md).
# Usage: scripts/thesis-scenarios.sh [BUILD_DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${1:-$root/build}/apps/quadgnc/quadgnc"
echo "| scenario | final error m | to 5 cm s | peak tilt (roll, pitch) deg | peak thrust N | bound excess | infeasible | fallbacks | solve median / max us |"
echo "|---|---|---|---|---|---|---|---|---|"
for s in thesis-polynomial thesis-tbvp thesis-tracking thesis-tracking-bounded thesis-tracking-weighted thesis-figure8 thesis-tbvp-wind hover-wind; do
  "$bin" run "$root/scenarios/$s.toml" --out "$root/out/$s" --quiet
  /usr/bin/env python3 - "$root/out/$s/summary.json" "$s" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
t = j["time_to_target_s"]
st = j["solve_time_us"]
print(f"| {sys.argv[2]} | {j['final_position_error_m']:.4f} | {'-' if t is None else f'{t:.1f}'} | "
      f"{j['max_tilt_deg']:.2f} ({j['max_abs_roll_deg']:.2f}, {j['max_abs_pitch_deg']:.2f}) | {j['max_thrust_n']:.2f} | {j['max_bound_violation']:.3g} | "
      f"{j['infeasible_solves']} | {j['fallbacks']} | {st['median']:.0f} / {st['max']:.0f} |")
PY
done
echo
"$bin" compare "$root/scenarios/thesis-tbvp.toml"
