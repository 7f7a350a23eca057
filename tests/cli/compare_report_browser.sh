#!/usr/bin/env bash
# quadgnc compare --out writes one overlay report (thesis fig. 7.23 style);
# headless Chromium renders it offline with no script errors, and each
# method's plotted 3D trajectory holds that method's logged data (points and
# final position equal DIR/<method>/log.csv), every figure drawn.
set -euo pipefail
bin="$1"; root="$2"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
source "$root/tests/cli/lib/browser.sh"
require_browser

"$bin" compare "$root/scenarios/thesis-polynomial.toml" --out "$tmp/out" > "$tmp/table.txt"
render_page "$tmp/out/report.html" "$tmp"
# The metric table and the terminal table lead with each method's verdict.
grep -q '<td>verdict</td><td>arrived</td><td>arrived</td><td>tracked</td>' "$tmp/dom.html" ||
  fail "compare report: no verdict row first"
grep -q '^method      verdict ' "$tmp/table.txt" || fail "compare table: no verdict column"

[ "$(field methods)" = "3" ] || fail "expected 3 methods, got $(field methods)"
[ "$(field errors)" = "0" ] || fail "page reported $(field errors) script errors"
[ "$(field plots)" = "9" ] || fail "expected 9 figures drawn, got $(field plots)"
IFS=';' read -r -a points <<< "$(field points)"
IFS=';' read -r -a finals <<< "$(field final)"
k=0
for method in polynomial tbvp tracking; do
  log="$tmp/out/$method/log.csv"
  [ -s "$log" ] || fail "missing $log"
  read -r rows ex ey ez <<< "$(log_tail "$log")"
  [ "${points[$k]}" = "$rows" ] || fail "$method: plotted ${points[$k]} points, log has $rows"
  close_to "${finals[$k]}" "$ex,$ey,$ez" ||
    fail "$method: plotted final ${finals[$k]}, log ends at $ex,$ey,$ez"
  k=$((k + 1))
done
echo "OK: compare report overlays 3 methods (${points[*]} points)"
