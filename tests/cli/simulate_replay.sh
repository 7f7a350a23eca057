#!/usr/bin/env bash
# quadgnc simulate: constant-torque and constant-force replays against their
# closed forms. Usage: bash simulate_replay.sh <quadgnc-binary> <repo-root>
set -euo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# 1. Constant roll torque 0.01 N m from rest, no gravity, 2 s:
#    w_x = tau/Ixx t, q = (cos(a/2), sin(a/2), 0, 0), a = tau t^2 / (2 Ixx).
cat > "$tmp/torque.csv" <<CSV
t,fx,fy,fz,tx,ty,tz
0,0,0,0,0.01,0,0
2,0,0,0,0.01,0,0
CSV
"$bin" simulate --wrench "$tmp/torque.csv" --out "$tmp/torque_out.csv" --no-gravity
head -1 "$tmp/torque_out.csv" | grep -qx 't,px,py,pz,vx,vy,vz,qw,qx,qy,qz,wx,wy,wz' \
  || { echo "bad header"; exit 1; }
rows=$(($(wc -l < "$tmp/torque_out.csv") - 1))
[ "$rows" -eq 201 ] || { echo "expected 201 rows (0..2 s every 10 ms), got $rows"; exit 1; }
awk -F, 'NR > 1 {
  t = $1; I = 17.2e-3; tau = 0.01; a = tau * t * t / (2 * I);
  e = 0;
  d = $12 - tau / I * t; if (d < 0) d = -d; if (d > e) e = d;
  d = $8 - cos(a / 2);   if (d < 0) d = -d; if (d > e) e = d;
  d = $9 - sin(a / 2);   if (d < 0) d = -d; if (d > e) e = d;
  for (i = 2; i <= 7; i++) { d = $i; if (d < 0) d = -d; if (d > e) e = d }
  if (e > worst) worst = e
} END {
  if (worst > 1e-8) { printf "constant torque: max error %g\n", worst; exit 1 }
}' "$tmp/torque_out.csv"

# 2. Thrust schedule with gravity from 10 m: 20 N for 1 s then 0 N for 0.5 s
#    (held 0.3 s beyond the last row); checks the zero-order hold of rows.
cat > "$tmp/climb.csv" <<CSV
# comment lines and blank lines are skipped

t,fx,fy,fz,tx,ty,tz
0,0,0,20,0,0,0
1,0,0,0,0,0,0
1.5,0,0,0,0,0,0
CSV
"$bin" simulate --wrench "$tmp/climb.csv" --out "$tmp/climb_out.csv" --position 0,0,10 \
  --duration 0.3
awk -F, 'NR > 1 {
  t = $1; m = 1.49; g = 9.81; a1 = 20 / m - g;
  if (t <= 1) { z = 10 + a1 * t * t / 2; v = a1 * t }
  else { s = t - 1; z = 10 + a1 / 2 + a1 * s - g * s * s / 2; v = a1 - g * s }
  d = $4 - z; if (d < 0) d = -d; if (d > e) e = d;
  d = $7 - v; if (d < 0) d = -d; if (d > e) e = d;
  last = t
} END {
  if (e > 1e-8) { printf "climb: max error %g\n", e; exit 1 }
  if (last < 1.7999 || last > 1.8001) { printf "climb: last t %g, expected 1.8\n", last; exit 1 }
}' "$tmp/climb_out.csv"

# 3. Ground: at rest on the ground with gravity and no thrust stays at z = 0.
cat > "$tmp/rest.csv" <<CSV
t,fx,fy,fz,tx,ty,tz
0,0,0,0,0,0,0
1,0,0,0,0,0,0
CSV
"$bin" simulate --wrench "$tmp/rest.csv" --out "$tmp/rest_out.csv"
awk -F, 'NR > 1 && ($4 != 0 || $7 != 0) { print "left the ground"; bad = 1 } END { exit bad }' \
  "$tmp/rest_out.csv"
echo "simulate replay: ok"
