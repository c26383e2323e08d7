#!/usr/bin/env bash
# What recording costs a lock-step trial: `bilated sim` (salad1, teleop-4ch, seed 0) without
# --out (A) and with --out (B), in pairs A B A B … in one run (default 7 pairs), wall time per
# process; prints each pair, the median of A, of B and of the per-pair ratios B/A, and the
# recorded file's size.
#     bench/record_overhead.sh [PAIRS] [SCENARIO]
# Target (issue 17): B/A ≤ 1.1 and a 7 s trial ≤ 2 MB. Builds bilated in release mode unless
# BILATED=path is given.
set -euo pipefail
cd "$(dirname "$0")/.."
PAIRS=${1:-7}
SCENARIO=${2:-scenarios/salad1.toml}
if [ -z "${BILATED:-}" ]; then
  cargo build --release -p daemon --bin bilated >&2
  BILATED="${CARGO_TARGET_DIR:-target}/release/bilated"
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
args=(sim --scenario "$SCENARIO" --method teleop-4ch --seed 0)
run_ms() { # prints the wall time of one run [ms]
  local t0=$EPOCHREALTIME
  "$BILATED" "$@" >/dev/null
  local t1=$EPOCHREALTIME
  awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.1f", (b - a) * 1000}'
}
"$BILATED" "${args[@]}" >/dev/null # warm the page cache
a=() b=() r=()
for i in $(seq 1 "$PAIRS"); do
  rm -f "$WORK/trial.mcap"
  ta=$(run_ms "${args[@]}")
  tb=$(run_ms "${args[@]}" --out "$WORK/trial.mcap")
  size=$(stat -c %s "$WORK/trial.mcap")
  ratio=$(awk -v a="$ta" -v b="$tb" 'BEGIN {printf "%.3f", b / a}')
  a+=("$ta") b+=("$tb") r+=("$ratio")
  printf 'pair %d: without %8.1f ms  with --out %8.1f ms  ratio %s  file %d bytes\n' \
    "$i" "$ta" "$tb" "$ratio" "$size"
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR%2)?v[(NR+1)/2]:(v[NR/2]+v[NR/2+1])/2}'; }
echo "median without: $(median "${a[@]}") ms, with --out: $(median "${b[@]}") ms," \
  "ratio (median of pairs): $(median "${r[@]}"), file $size bytes"
