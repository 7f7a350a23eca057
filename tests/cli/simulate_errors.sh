#!/usr/bin/env bash
# quadgnc simulate: malformed wrench files give a nonzero exit and a message
# naming the line (and column). Usage: bash simulate_errors.sh <quadgnc-binary> <repo-root>
set -uo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail=0

expect_error() {  # name, expected message fragment, file content
  local name="$1" fragment="$2"
  printf '%b' "$3" > "$tmp/$name.csv"
  if "$bin" simulate --wrench "$tmp/$name.csv" --out "$tmp/$name.out" 2> "$tmp/$name.err" >/dev/null; then
    echo "$name: expected a nonzero exit"; fail=1; return
  fi
  if ! grep -qF -- "$fragment" "$tmp/$name.err"; then
    echo "$name: message lacks '$fragment':"; cat "$tmp/$name.err"; fail=1
  fi
}

expect_error non_numeric "line 3, column fy: not a number ('abc')" \
  't,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0,0\n0.5,0,abc,0,0,0,0\n'
expect_error missing_column "line 1: header is missing column 'tz'" \
  't,fx,fy,fz,tx,ty\n0,0,0,0,0,0\n'
expect_error nan "line 2, column fz: must be finite" \
  't,fx,fy,fz,tx,ty,tz\n0,0,0,nan,0,0,0\n'
expect_error non_monotonic "line 4, column t: time must be strictly increasing" \
  't,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n'
expect_error short_row "line 2: expected 7 fields" \
  't,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0\n'
expect_error empty "empty file" ''
expect_error header_only "no data rows" 't,fx,fy,fz,tx,ty,tz\n'

# Missing file and bad options.
if "$bin" simulate --wrench "$tmp/nope.csv" --out "$tmp/x.csv" 2>/dev/null; then
  echo "missing file: expected a nonzero exit"; fail=1
fi
printf 't,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n' > "$tmp/ok.csv"
if "$bin" simulate --wrench "$tmp/ok.csv" --out "$tmp/x.csv" --quaternion 0,0,0,0 2>/dev/null; then
  echo "zero quaternion: expected a nonzero exit"; fail=1
fi
if "$bin" simulate --wrench "$tmp/ok.csv" --out "$tmp/x.csv" --position 0,0,-1 2>/dev/null; then
  echo "below ground: expected a nonzero exit"; fail=1
fi
exit $fail
