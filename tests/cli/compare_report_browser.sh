#!/usr/bin/env bash
# quadgnc compare --out writes one overlay report (thesis fig. 7.23 style);
# headless Chromium renders it offline with no script errors, and each
# method's plotted 3D trajectory holds that method's logged data (points and
# final position equal DIR/<method>/log.csv), every figure drawn.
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

"$bin" compare "$root/scenarios/thesis-polynomial.toml" --out "$tmp/out" > "$tmp/table.txt"
report="$tmp/out/report.html"
[ -s "$report" ] || fail "compare did not write report.html"
if grep -q '<script[^>]*src=' "$report"; then fail "report.html loads an external script"; fi

timeout 60 "$browser" --headless --no-sandbox --disable-gpu --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --user-data-dir="$tmp/profile" \
  --host-resolver-rules='MAP * ~NOTFOUND' --enable-logging=stderr --v=0 \
  --virtual-time-budget=5000 --dump-dom "file://$report" > "$tmp/dom.html" 2> "$tmp/console.txt" ||
  fail "chromium failed"

check="$(grep -o '<pre id="check">[^<]*' "$tmp/dom.html" | sed 's/.*>//')"
echo "compare report check: $check"
[ -n "$check" ] || fail "no check line in the rendered page"
if grep -q "Uncaught" "$tmp/console.txt"; then grep "Uncaught" "$tmp/console.txt" >&2; fail "console errors"; fi

field() { sed -n "s/.*$1=\([^ ]*\).*/\1/p" <<< "$check"; }
[ "$(field methods)" = "3" ] || fail "expected 3 methods, got $(field methods)"
[ "$(field errors)" = "0" ] || fail "page reported $(field errors) script errors"
[ "$(field plots)" = "8" ] || fail "expected 8 figures drawn, got $(field plots)"
IFS=';' read -r -a points <<< "$(field points)"
IFS=';' read -r -a finals <<< "$(field final)"
k=0
for method in polynomial tbvp tracking; do
  log="$tmp/out/$method/log.csv"
  [ -s "$log" ] || fail "missing $log"
  read -r rows ex ey ez <<< "$(awk -F, '
    /^#/ { next }
    !hdr { for (i = 1; i <= NF; ++i) col[$i] = i; hdr = 1; next }
    { n++; x = $col["p_x_m"]; y = $col["p_y_m"]; z = $col["p_z_m"] }
    END { printf "%d %.9g %.9g %.9g", n, x, y, z }' "$log")"
  [ "${points[$k]}" = "$rows" ] || fail "$method: plotted ${points[$k]} points, log has $rows"
  awk -v a="${finals[$k]}" -v b="$ex,$ey,$ez" 'BEGIN {
    split(a, p, ","); split(b, e, ",");
    for (i = 1; i <= 3; ++i) if ((p[i] - e[i]) > 6e-4 || (e[i] - p[i]) > 6e-4) exit 1 }' ||
    fail "$method: plotted final ${finals[$k]}, log ends at $ex,$ey,$ez"
  k=$((k + 1))
done
echo "OK: compare report overlays 3 methods (${points[*]} points)"
