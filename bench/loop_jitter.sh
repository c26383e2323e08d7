#!/usr/bin/env bash
# Wake-up jitter of bilated's 1 kHz loop next to cyclictest, side by side in one run at the
# same SCHED_FIFO priority, plus the loop's work time.
#     bench/loop_jitter.sh [SECONDS] [PRIORITY]        (default 30 s, priority 80; needs root
#                                                        or CAP_SYS_NICE for SCHED_FIFO)
# Targets: bilated wake-up p99 within 1.5x of cyclictest's p99; loop work p99 < 50 us.
# Needs cyclictest (make -f mk/system.mk system-deps) and builds bilated in release mode.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_RUN=${1:-30}
PRIO=${2:-80}
command -v cyclictest >/dev/null || { echo "loop_jitter: cyclictest missing: make -f mk/system.mk system-deps" >&2; exit 2; }
if [ -z "${BILATED:-}" ]; then   # BILATED=path skips the build
  cargo build --release -p daemon --bin bilated >&2
  BILATED="${CARGO_TARGET_DIR:-target}/release/bilated"
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/bench.toml" <<TOML
[loop]
mode = "teleop-4ch"
[ipc]
prefix = "bench-jitter-$$/"
[rt]
sched_fifo = true
priority = $PRIO
lock_memory = true
[recording]
start = true
dir = "$WORK/rec"
TOML
LOOPS=$((SECONDS_RUN * 1000))
cyclictest -m -q -p "$PRIO" -i 1000 -t 1 -l "$LOOPS" -h 10000 > "$WORK/cyclictest.txt" &
CT=$!
"$BILATED" run --config "$WORK/bench.toml" --duration "$SECONDS_RUN" > "$WORK/bilated.json" 2> "$WORK/bilated.err"
wait "$CT"
# cyclictest -h: "NNNNNN CCCCCC" lines = latency [us], count.
CT_P99=$(awk '/^[0-9]+[ \t]+[0-9]+/ { lat[NR]=$1+0; cnt[NR]=$2+0; n+=$2 } END {
  need = n * 0.99; s = 0; for (i = 1; i <= NR; i++) if (i in cnt) { s += cnt[i]; if (s >= need) { print lat[i]; exit } } }' "$WORK/cyclictest.txt")
CT_P50=$(awk '/^[0-9]+[ \t]+[0-9]+/ { lat[NR]=$1+0; cnt[NR]=$2+0; n+=$2 } END {
  need = n * 0.50; s = 0; for (i = 1; i <= NR; i++) if (i in cnt) { s += cnt[i]; if (s >= need) { print lat[i]; exit } } }' "$WORK/cyclictest.txt")
CT_MAX=$(awk '/# Max Latencies/ { print $4+0 }' "$WORK/cyclictest.txt")
STATS=$(grep 'loop stats:' "$WORK/bilated.err")
field() { sed -n "s/.*$1_us p50=\([0-9.]*\) p99=\([0-9.]*\) max=\([0-9.]*\).*/\\$2/p" <<<"$STATS"; }
B_P50=$(field wakeup 1); B_P99=$(field wakeup 2); B_MAX=$(field wakeup 3)
W_P50=$(field work 1); W_P99=$(field work 2); W_MAX=$(field work 3)
OVERRUNS=$(sed -n 's/.*overruns=\([0-9]*\).*/\1/p' <<<"$STATS")
FIFO=$(grep -o '"sched_fifo":[a-z]*' "$WORK/bilated.json" || true)
echo "loop_jitter: $SECONDS_RUN s, SCHED_FIFO priority $PRIO ($FIFO), $(nproc) CPUs, $(uname -r)"
printf '%-28s p50 %8s us  p99 %8s us  max %8s us\n' "cyclictest wake-up" "$CT_P50" "$CT_P99" "$CT_MAX"
printf '%-28s p50 %8s us  p99 %8s us  max %8s us\n' "bilated wake-up" "$B_P50" "$B_P99" "$B_MAX"
printf '%-28s p50 %8s us  p99 %8s us  max %8s us  overruns %s\n' "bilated loop work" "$W_P50" "$W_P99" "$W_MAX" "$OVERRUNS"
awk -v b="$B_P99" -v c="$CT_P99" -v w="$W_P99" 'BEGIN {
  r = (c > 0) ? b / c : 0
  printf "wake-up p99 ratio bilated/cyclictest = %.2f (target <= 1.5): %s\n", r, (r <= 1.5 ? "PASS" : "MISS")
  printf "loop work p99 = %s us (target < 50): %s\n", w, (w < 50 ? "PASS" : "MISS") }'
