#!/usr/bin/env bash
# The README's test command, `cargo build --release && cargo test --release`, N times in a row
# with two CPU hogs running (two busy shell loops at normal priority: on a 2-core machine the
# tests get about half of it). Stops at the first failing run; every run's whole output is kept.
#
#   tools/test_under_load.sh [N=20] [LOG_DIR=out/under-load]
#
# One line per run: exit status, the summed cargo test counts, the SKIP lines (a test that
# skipped for want of Python or Chromium), the 1-minute load average at its end and its time.
# Exit status 0 when all N runs passed, 1 otherwise. The hogs are killed on any exit.
set -uo pipefail
cd "$(dirname "$0")/.."
n="${1:-20}"
log_dir="${2:-out/under-load}"
mkdir -p "$log_dir"

hogs=()
stop_hogs() { [ "${#hogs[@]}" -gt 0 ] && kill "${hogs[@]}" 2>/dev/null; wait 2>/dev/null; }
trap stop_hogs EXIT
trap 'exit 130' INT TERM
for _ in 1 2; do
    (while :; do :; done) &
    hogs+=("$!")
done
echo "two CPU hogs running (pids ${hogs[*]}), $(nproc) cores; logs in $log_dir"

green=0
for i in $(seq 1 "$n"); do
    log="$log_dir/run_$i.log"
    t0=$(date +%s)
    (cargo build --release && cargo test --release) >"$log" 2>&1
    rc=$?
    t1=$(date +%s)
    # `test result: ok. 355 passed; 0 failed; 1 ignored; ...`, one line per test binary.
    counts=$(awk '/^test result:/ { for (k = 1; k <= NF; k++) { v = $k + 0;
                 if ($(k+1) ~ /^passed/) p += v; if ($(k+1) ~ /^failed/) f += v;
                 if ($(k+1) ~ /^ignored/) g += v } }
                 END { printf "%d passed, %d failed, %d ignored", p, f, g }' "$log")
    skips=$(grep -c '^SKIP ' "$log")
    load=$(cut -d' ' -f1 /proc/loadavg)
    printf 'run %d/%d: exit %d, %s, %d SKIP, load %s, %d s\n' \
        "$i" "$n" "$rc" "$counts" "$skips" "$load" "$((t1 - t0))"
    if [ "$rc" -ne 0 ]; then
        grep -E '^(---- |test .* FAILED|failures:|error)' "$log" | head -20
        echo "run $i failed after $green green in a row: $log"
        exit 1
    fi
    green=$((green + 1))
done
echo "$green of $n runs green in a row with two CPU hogs"
