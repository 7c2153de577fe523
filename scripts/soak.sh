#!/usr/bin/env bash
# The soak run (docs/RELIABILITY.md, "Soak"): a realtime `cdpr session` at 1 kHz for
# DURATION seconds (default 600) on the `fault-soak` scenario (the default session's robot
# and patient, with enough reaches for 10 minutes), the resident memory of all five
# processes (session, plant, controller, hmi, logger) sampled every second from
# /proc/<pid>/status (VmRSS, RssAnon, RssShmem), and a report of the growth per process
# after the warm-up (target: flat, <= 1 MiB), the deadline misses and the round-trip
# percentiles. It fails (exit 1) when a process grew by more than 1 MiB.
#
# Usage: scripts/soak.sh [DURATION_S [WARMUP_S]]     (run from the workspace root, on an
#        idle machine: other load shows up as deadline misses, not as memory)
#
# It runs the test `soak_memory_stays_flat_after_warm_up` of crates/cli/tests/faults.rs
# with CDPR_SOAK_S set (without it, the test is the 20 s CI variant).
# Outputs, in target/fault-tests/soak/: session.mcap, summary.json, the plots, rss.csv
# (t_s,process,pid,vmrss_kib,rss_anon_kib,rss_shmem_kib) and soak.txt (the report).
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-600}"
warmup="${2:-30}"
cargo build -p cli --tests --quiet
log="$(mktemp)"
status=0
CDPR_SOAK_S="$duration" CDPR_SOAK_WARMUP_S="$warmup" \
    cargo test -p cli --test faults --quiet -- --exact soak_memory_stays_flat_after_warm_up --nocapture \
    >"$log" 2>&1 || status=$?
mkdir -p target/fault-tests/soak
# The report: from the SOAK heading to the end of its block.
sed -n '/^SOAK /,/samples per process/p' "$log" | tee target/fault-tests/soak/soak.txt
if [ "$status" -ne 0 ]; then
    echo "soak: FAILED (exit $status); the test output follows" >&2
    cat "$log" >&2
fi
rm -f "$log"
exit "$status"
