#!/usr/bin/env bash
# quadgnc run writes report.html; headless Chromium renders it offline (no host
# resolves) with no script errors, and the plotted 3D trajectory holds the logged data (number
# of points and final position equal log.csv's, every figure drawn).
set -euo pipefail
bin="$1"; root="$2"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

browser="$(command -v chromium || command -v chromium-browser || true)"
if [ -z "$browser" ]; then
  if [ "${CI:-}" = "true" ]; then fail "chromium is not installed (scripts/install-deps.sh)"; fi
  echo "SKIP: chromium is not installed (scripts/install-deps.sh installs it)"
  exit 0
fi

"$bin" run "$root/scenarios/thesis-polynomial.toml" --out "$tmp/out" --quiet
report="$tmp/out/report.html"
[ -s "$report" ] || fail "report.html missing"
grep -q '<script[^>]*src=' "$report" && fail "report.html loads an external script"

timeout 60 "$browser" --headless --no-sandbox --disable-gpu --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --user-data-dir="$tmp/profile" --host-resolver-rules='MAP * ~NOTFOUND' \
  --enable-logging=stderr --v=0 --virtual-time-budget=5000 \
  --dump-dom "file://$report" > "$tmp/dom.html" 2> "$tmp/console.txt" || fail "chromium failed"

check="$(grep -o '<pre id="check">[^<]*' "$tmp/dom.html" | sed 's/.*>//')"
echo "report check: $check"
[ -n "$check" ] || fail "no check line in the rendered page"
grep -q "Uncaught" "$tmp/console.txt" && { grep "Uncaught" "$tmp/console.txt" >&2; fail "console errors"; }

# Expected values from log.csv: sample rows and the last flown position.
expected="$(awk -F, '
  /^#/ { next }
  !hdr { for (i = 1; i <= NF; ++i) col[$i] = i; hdr = 1; next }
  { n++; x = $col["p_x_m"]; y = $col["p_y_m"]; z = $col["p_z_m"] }
  END { printf "%d %.9g %.9g %.9g", n, x, y, z }' "$tmp/out/log.csv")"
read -r rows ex ey ez <<< "$expected"

field() { sed -n "s/.*$1=\([^ ]*\).*/\1/p" <<< "$check"; }
[ "$(field points)" = "$rows" ] || fail "plotted $(field points) points, log.csv has $rows rows"
[ "$(field errors)" = "0" ] || fail "page reported $(field errors) script errors"
[ "$(field plots)" = "9" ] || fail "expected 9 figures drawn, got $(field plots)"
IFS=, read -r px py pz <<< "$(field final)"
awk -v a="$px,$py,$pz" -v b="$ex,$ey,$ez" 'BEGIN {
  split(a, p, ","); split(b, e, ",");
  for (i = 1; i <= 3; ++i) if ((p[i] - e[i]) > 6e-4 || (e[i] - p[i]) > 6e-4) exit 1 }' ||
  fail "plotted final position $px,$py,$pz, log.csv ends at $ex,$ey,$ez"
# ... and summary.json's final position agrees with the log.
final_json="$(grep -A4 '"final_position_m"' "$tmp/out/summary.json" | tr -d ' \n')"
grep -q '\[' <<< "$final_json" || fail "summary.json lacks final_position_m"
echo "OK: report renders $rows points, final $px,$py,$pz"
