#!/usr/bin/env bash
# Instructions executed inside MpcGuidanceSolver::solve for each standard
# problem, counted by callgrind: deterministic for a given binary, whatever
# else the machine is doing, so two builds can be compared on a busy machine.
#
#   scripts/count-instructions.sh [BINARY] [PROBLEM...]
#
# Per problem it prints two numbers:
#   cold  instructions of one repeated cold solve: (R3 - R1) / 2 of
#         `quadgnc bench --problem P --repeats R`;
#   rest  the rest of that bench run: the first solve, the pre-run, the
#         150-sample cold and warm receding-horizon runs.
# Needs valgrind. BINARY defaults to build/apps/quadgnc/quadgnc.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${1:-$root/build/apps/quadgnc/quadgnc}"
shift || true
problems=("$@")
if [ ${#problems[@]} -eq 0 ]; then
  problems=(tbvp-thesis-N150 tracking-thesis-N150 tracking-thesis-N150-P10
            tracking-figure8-N30 tracking-figure8-N10 tbvp-tilt-N150)
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
count() {  # problem repeats -> instructions
  valgrind --tool=callgrind --callgrind-out-file="$work/cg" \
    --toggle-collect='quadgnc::guidance::MpcGuidanceSolver::solve*' \
    "$bin" bench --problem "$1" --repeats "$2" >/dev/null 2>"$work/log"
  grep -m1 '^summary:' "$work/cg" | awk '{print $2}'
}
printf '%-26s %14s %16s\n' problem cold rest
for p in "${problems[@]}"; do
  i1=$(count "$p" 1)
  i3=$(count "$p" 3)
  cold=$(( (i3 - i1) / 2 ))
  printf '%-26s %14d %16d\n' "$p" "$cold" "$(( i1 - cold ))"
done
