#!/usr/bin/env bash
# Instruction counts per solve of the general families' tension solvers, core against
# Clarabel (docs/GENERAL_ROBOTS.md): for each shape and solver, examples/solver_counts.rs
# runs under `valgrind --tool=callgrind` once with 0 solves and once with COUNT, and the
# difference divided by COUNT is the cost of one solve (setup, case generation and the
# Clarabel solvers' construction cancel). Counts do not depend on the machine's load, which
# criterion's timings on a shared machine do.
#
# Usage: scripts/solver_counts.sh [CORE_COUNT [CLARABEL_COUNT]]   (from the workspace root;
#        defaults 2000 and 200; needs valgrind)
set -euo pipefail
cd "$(dirname "$0")/.."
core_count="${1:-2000}"
clarabel_count="${2:-200}"
cargo build --release --example solver_counts >&2
bin=target/release/examples/solver_counts
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

ir() { # shape solver count -> total instructions
    valgrind --tool=callgrind --callgrind-out-file="$out/cg" "$bin" "$1" "$2" "$3" \
        2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}

printf '| shape | solver | instructions per solve |\n|---|---|---|\n'
for shape in point3x4 point3x6 body6x7 body6x8 body6x12; do
    for solver in core_min_norm core_min_sum core_scaled general_min_norm general_min_sum \
        clarabel_qp clarabel_lp clarabel_scaled; do
        case "$solver" in clarabel_*) n="$clarabel_count" ;; *) n="$core_count" ;; esac
        zero=$(ir "$shape" "$solver" 0)
        full=$(ir "$shape" "$solver" "$n")
        printf '| %s | %s | %s |\n' "$shape" "$solver" "$(( (full - zero) / n ))"
    done
done
