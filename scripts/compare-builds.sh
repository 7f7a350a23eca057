#!/usr/bin/env bash
# Compares the behaviour of two quadgnc builds, timings aside: for
# restructuring work, whose results must not move.
#
#   scripts/compare-builds.sh OLD_BUILD NEW_BUILD [--repeats N] [--keep DIR]
#                             [--ignore-added] [--scenario FILE]...
#
# OLD_BUILD and NEW_BUILD are CMake build directories holding
# apps/quadgnc/quadgnc (or the quadgnc executables themselves).
#
# 1. `quadgnc bench --json --repeats N` (default N = 3) of both: per standard
#    problem, every field but the timings is compared exactly (status,
#    iterations, objective as printed with round-trip precision, horizon,
#    variables, constraints, active_set_rows, polished, reused_factorization,
#    warm_mean_iterations). Ignored: every key ending in `_us` (median_us,
#    p99_us, floor_median_us, floor_p99_us, cold_median_us, warm_median_us,
#    first_us).
# 2. Every shipped scenario, scenarios/*.toml of this checkout (or only the
#    --scenario files given), flown by both
#    (`quadgnc run S --out DIR --quiet`):
#    - summary.json compared exactly, without the wall-clock solve times
#      (solve_time_us.median, solve_time_us.p99, solve_time_us.max; the solve
#      count solve_time_us.count is compared). In general a key is ignored
#      when its name ends in `_us` or contains `wall` or `elapsed`, except
#      a `count` below it.
#    - log.csv compared row by row as text (values are printed with %.9g),
#      without its comment line and its timing column solve_time_us.
#    report.html is not compared (it embeds the same data and timings).
# --keep DIR keeps both builds' outputs in DIR (default: a temporary folder).
# --ignore-added compares only what the old build writes: summary.json keys
# and log.csv columns that only the new build writes are left out (for a
# change that adds outputs and must not move the old ones).
#
# Prints one line per item, "identical" or "DIFFERENT: <first difference>";
# exits 1 when anything differs or fails to run, 0 otherwise.
set -uo pipefail

usage() {
  echo "usage: $0 OLD_BUILD NEW_BUILD [--repeats N] [--keep DIR] [--ignore-added] [--scenario FILE]..." >&2
  exit 2
}
[ $# -ge 2 ] || usage
old_arg=$1 new_arg=$2
shift 2
repeats=3
keep=""
scenarios=()
ignore_added=0
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) repeats=${2:?}; shift 2 ;;
    --keep) keep=${2:?}; shift 2 ;;
    --ignore-added) ignore_added=1; shift ;;
    --scenario) scenarios+=("${2:?}"); shift 2 ;;
    *) usage ;;
  esac
done

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=/usr/bin/python3

binary_of() {
  if [ -f "$1" ] && [ -x "$1" ]; then
    echo "$1"
  elif [ -x "$1/apps/quadgnc/quadgnc" ]; then
    echo "$1/apps/quadgnc/quadgnc"
  else
    echo "no quadgnc executable in '$1'" >&2
    return 1
  fi
}
old_bin=$(binary_of "$old_arg") || exit 2
new_bin=$(binary_of "$new_arg") || exit 2

if [ -n "$keep" ]; then
  work=$keep
  mkdir -p "$work"
else
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi

failures=0
report() {  # report ITEM STATUS_LINE
  printf '%-40s %s\n' "$1" "$2"
  case "$2" in identical) ;; *) failures=$((failures + 1)) ;; esac
}

# The comparison of two outputs: kind is bench, summary or log.
compare() {  # compare KIND OLD_FILE NEW_FILE
  IGNORE_ADDED=$ignore_added "$python" - "$@" <<'PY'
import csv, json, os, re, sys

kind, old_path, new_path = sys.argv[1:4]
IGNORE_ADDED = os.environ.get("IGNORE_ADDED") == "1"
TIMING = re.compile(r"(_us$|wall|elapsed)")


def is_timing(path):
    names = path.split(".")
    if names[-1] == "count":
        return False
    return any(TIMING.search(n) for n in names)


def flatten(value, prefix=""):
    """JSON value -> {dotted path: leaf}, lists indexed by position."""
    out = {}
    if isinstance(value, dict):
        for k, v in value.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}[{i}]"))
    else:
        out[prefix] = value
    return out


def first_json_difference(a, b):
    fa = {k: v for k, v in flatten(a).items() if not is_timing(k)}
    fb = {k: v for k, v in flatten(b).items() if not is_timing(k)}
    keys = set(fa) if IGNORE_ADDED else set(fa) | set(fb)
    for k in sorted(keys):
        if k not in fa:
            return f"{k}: only in new ({fb[k]!r})"
        if k not in fb:
            return f"{k}: only in old ({fa[k]!r})"
        va, vb = fa[k], fb[k]
        # Compare as printed: repr of a float is its shortest round-trip text.
        if type(va) is not type(vb) or repr(va) != repr(vb):
            return f"{k}: {va!r} -> {vb!r}"
    return None


def read_log(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
    if not rows:
        return [], []
    header, body = rows[0], rows[1:]
    keep = [i for i, name in enumerate(header) if not is_timing(name)]
    return [header[i] for i in keep], [[r[i] for i in keep] for r in body]


def first_log_difference(a_path, b_path):
    ha, ra = read_log(a_path)
    hb, rb = read_log(b_path)
    if IGNORE_ADDED and set(ha) <= set(hb):
        keep = [hb.index(name) for name in ha]
        hb, rb = ha, [[r[i] for i in keep] for r in rb]
    if ha != hb:
        return f"columns differ: {ha} -> {hb}"
    for n, (x, y) in enumerate(zip(ra, rb)):
        if x != y:
            for col, u, v in zip(ha, x, y):
                if u != v:
                    return f"row {n + 1} (t_s = {x[0]}), {col}: {u} -> {v}"
            return f"row {n + 1}: length {len(x)} -> {len(y)}"
    if len(ra) != len(rb):
        return f"rows: {len(ra)} -> {len(rb)}"
    return None


if kind == "log":
    diff = first_log_difference(old_path, new_path)
else:
    with open(old_path) as f:
        a = json.load(f)
    with open(new_path) as f:
        b = json.load(f)
    if kind == "bench":
        # One line per problem, matched by name.
        pa = {p["name"]: p for p in a["problems"]}
        pb = {p["name"]: p for p in b["problems"]}
        for name in list(pa) + [n for n in pb if n not in pa]:
            if name not in pa or name not in pb:
                d = "only in " + ("new" if name not in pa else "old")
            else:
                d = first_json_difference(pa[name], pb[name])
            print(f"bench {name}\t" + ("identical" if d is None else "DIFFERENT: " + d))
        sys.exit(0)
    diff = first_json_difference(a, b)
print("identical" if diff is None else "DIFFERENT: " + diff)
PY
}

# 1. Solver bench.
for side in old new; do
  bin_var=${side}_bin
  if ! "${!bin_var}" bench --json --repeats "$repeats" >"$work/bench-$side.json" 2>"$work/bench-$side.err"; then
    report "bench ($side)" "DIFFERENT: quadgnc bench failed: $(head -c 300 "$work/bench-$side.err")"
  fi
done
if [ -s "$work/bench-old.json" ] && [ -s "$work/bench-new.json" ]; then
  while IFS=$'\t' read -r item status; do
    if [ -z "$status" ]; then  # not a result line: the comparison itself failed
      report "bench" "DIFFERENT: comparison failed: $item"
    else
      report "$item" "$status"
    fi
  done < <(compare bench "$work/bench-old.json" "$work/bench-new.json" 2>&1)
fi

# 2. Shipped scenarios.
shopt -s nullglob
[ ${#scenarios[@]} -gt 0 ] || scenarios=("$root"/scenarios/*.toml)
[ ${#scenarios[@]} -gt 0 ] || { echo "no scenarios in $root/scenarios" >&2; exit 2; }
for s in "${scenarios[@]}"; do
  name=$(basename "$s" .toml)
  ok=1
  for side in old new; do
    bin_var=${side}_bin
    out="$work/$side/$name"
    rm -rf "$out"
    mkdir -p "$work/$side"
    if ! "${!bin_var}" run "$s" --out "$out" --quiet >"$out.log" 2>&1; then
      report "$name ($side run)" "DIFFERENT: quadgnc run failed: $(head -c 300 "$out.log")"
      ok=0
    fi
  done
  [ $ok = 1 ] || continue
  for file in summary.json log.csv; do
    kind=summary
    [ "$file" = log.csv ] && kind=log
    report "$name $file" "$(compare $kind "$work/old/$name/$file" "$work/new/$name/$file" 2>&1 | tail -n 1)"
  done
done

if [ $failures -gt 0 ]; then
  echo "$failures item(s) DIFFERENT"
  exit 1
fi
echo "all identical"
