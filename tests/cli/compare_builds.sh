#!/usr/bin/env bash
# scripts/compare-builds.sh: a build compared with itself is identical (the
# bench and every shipped scenario, run twice, agree to the bit, timings
# aside), and a difference of one ulp in one summary value is reported as
# that value and makes the script fail.
# Usage: bash compare_builds.sh <quadgnc-binary> <repo-root>
set -uo pipefail
bin="$1" root="$2"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail=0

if ! "$root/scripts/compare-builds.sh" "$bin" "$bin" --repeats 1 >"$tmp/self.txt" 2>&1; then
  echo "a build against itself: expected exit 0"; cat "$tmp/self.txt"; fail=1
fi
grep -q "^all identical$" "$tmp/self.txt" || { echo "no 'all identical' line"; fail=1; }
grep -q "thesis-tbvp summary.json *identical" "$tmp/self.txt" || { echo "thesis-tbvp not compared"; fail=1; }

# A binary whose summary.json max_tilt_deg is one ulp larger and whose
# solve times are doubled (timings must be ignored).
cat >"$tmp/perturbed" <<WRAP
#!/usr/bin/env bash
"$bin" "\$@" || exit \$?
[ "\$1" = run ] || exit 0
out=""; prev=""; for a in "\$@"; do [ "\$prev" = --out ] && out=\$a; prev=\$a; done
/usr/bin/python3 - "\$out/summary.json" <<'PY'
import json, math, sys
d = json.load(open(sys.argv[1]))
d["max_tilt_deg"] = math.nextafter(d["max_tilt_deg"], math.inf)
d["solve_time_us"]["median"] *= 2
json.dump(d, open(sys.argv[1], "w"), indent=2)
PY
WRAP
chmod +x "$tmp/perturbed"
if "$root/scripts/compare-builds.sh" "$bin" "$tmp/perturbed" --repeats 1 \
    --scenario "$root/scenarios/thesis-tbvp.toml" >"$tmp/diff.txt" 2>&1; then
  echo "a perturbed summary: expected a nonzero exit"; cat "$tmp/diff.txt"; fail=1
fi
grep -q "thesis-tbvp summary.json *DIFFERENT: max_tilt_deg:" "$tmp/diff.txt" ||
  { echo "the perturbed value is not named:"; cat "$tmp/diff.txt"; fail=1; }
grep -q "thesis-tbvp log.csv *identical" "$tmp/diff.txt" || { echo "log.csv should agree"; fail=1; }
[ "$(grep -c " DIFFERENT: " "$tmp/diff.txt")" = 1 ] || { echo "expected exactly one difference:"; cat "$tmp/diff.txt"; fail=1; }

# A binary that adds a summary key and a log column (and changes nothing
# else): DIFFERENT by default, identical with --ignore-added; a changed old
# value is still caught with --ignore-added.
cat >"$tmp/added" <<WRAP
#!/usr/bin/env bash
"$bin" "\$@" || exit \$?
[ "\$1" = run ] || exit 0
out=""; prev=""; for a in "\$@"; do [ "\$prev" = --out ] && out=\$a; prev=\$a; done
/usr/bin/python3 - "\$out" "\${PERTURB:-0}" <<'PY'
import json, math, sys
out, perturb = sys.argv[1], sys.argv[2] == "1"
d = json.load(open(out + "/summary.json"))
d["added_field"] = 1
if perturb:
    d["max_tilt_deg"] = math.nextafter(d["max_tilt_deg"], math.inf)
json.dump(d, open(out + "/summary.json", "w"), indent=2)
lines = open(out + "/log.csv").read().splitlines()
body = [l if l.startswith("#") else l + (",added_col" if i == 1 else ",0")
        for i, l in enumerate(lines)]
open(out + "/log.csv", "w").write("\\n".join(body) + "\\n")
PY
WRAP
chmod +x "$tmp/added"
tbvp="$root/scenarios/thesis-tbvp.toml"
if "$root/scripts/compare-builds.sh" "$bin" "$tmp/added" --repeats 1 --scenario "$tbvp" \
    >"$tmp/added.txt" 2>&1; then
  echo "added outputs without --ignore-added: expected a nonzero exit"; cat "$tmp/added.txt"; fail=1
fi
grep -q "thesis-tbvp summary.json *DIFFERENT: added_field: only in new" "$tmp/added.txt" ||
  { echo "the added key is not named:"; cat "$tmp/added.txt"; fail=1; }
if ! "$root/scripts/compare-builds.sh" "$bin" "$tmp/added" --repeats 1 --ignore-added \
    --scenario "$tbvp" >"$tmp/ignored.txt" 2>&1; then
  echo "added outputs with --ignore-added: expected exit 0"; cat "$tmp/ignored.txt"; fail=1
fi
grep -q "thesis-tbvp log.csv *identical" "$tmp/ignored.txt" || { echo "log.csv with an added column"; cat "$tmp/ignored.txt"; fail=1; }
if PERTURB=1 "$root/scripts/compare-builds.sh" "$bin" "$tmp/added" --repeats 1 --ignore-added \
    --scenario "$tbvp" >"$tmp/both.txt" 2>&1; then
  echo "a changed old value with --ignore-added: expected a nonzero exit"; cat "$tmp/both.txt"; fail=1
fi
grep -q "thesis-tbvp summary.json *DIFFERENT: max_tilt_deg:" "$tmp/both.txt" ||
  { echo "the changed old value is not named:"; cat "$tmp/both.txt"; fail=1; }
exit $fail
