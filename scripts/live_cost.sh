#!/usr/bin/env bash
# The live view's cost on the real-time loop: realtime sessions of the default exercise,
# alternating one without the live view and one with `--live` and Foxglove's own WebSocket
# client (tools/foxglove-check/live.mjs, validating every message) subscribed, and prints
# each run's round-trip p50/p99 and deadline misses from the plant's closing line.
#
#   scripts/live_cost.sh [PAIRS] [DURATION_S] [TOPICS]
#       PAIRS       pairs of runs (default 3)
#       DURATION_S  simulated seconds per run (default 20)
#       TOPICS      the client's topics, comma-separated (default: all seven)
#   LIVE_RATE=HZ    the live view's rate per topic (default: the session's, 100 Hz)
#   CLIENT_CPUS=L   run the client under `taskset -c L` (default: wherever Linux puts it)
#
# Uses the release build (cargo build --release -p cli). Run it on an otherwise idle
# machine: every run shares the cores with whatever else runs.
set -euo pipefail
cd "$(dirname "$0")/.."
pairs="${1:-3}"
dur="${2:-20}"
topics="${3:-/plant/sensors,/plant/truth,/controller/command,/controller/status,/hmi/target,/scene,/tf}"
cargo build --release -q -p cli
bin=target/release/cdpr
[ -d tools/foxglove-check/node_modules ] || (cd tools/foxglove-check && npm ci --no-audit --no-fund --loglevel=error)
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
port=18765
figures() { grep -o 'round trip p50 [0-9]* µs, p99 [0-9]* µs.*deadline misses' "$1" | sed 's/, p99.9 [0-9]* µs, max [0-9]* µs//'; }
printf '%-6s %-28s %s\n' pair run figures
for k in $(seq 1 "$pairs"); do
  "$bin" session --duration "$dur" --out "$work/off-$k" --prefix "livecost-off-$k-$$" >"$work/off-$k.log" 2>&1
  printf '%-6s %-28s %s\n' "$k" "without the live view" "$(figures "$work/off-$k.log")"
  port=$((port + 1))
  "$bin" session --duration "$dur" --out "$work/on-$k" --prefix "livecost-on-$k-$$" \
    --live "127.0.0.1:$port" ${LIVE_RATE:+--live-rate "$LIVE_RATE"} >"$work/on-$k.log" 2>&1 &
  session=$!
  ${CLIENT_CPUS:+taskset -c "$CLIENT_CPUS"} node tools/foxglove-check/live.mjs "ws://127.0.0.1:$port" --topics "$topics" \
    --min 100000000 --timeout "$((dur + 30))" >"$work/client-$k.json" 2>&1 &
  client=$!
  wait "$session"
  kill -TERM "$client" 2>/dev/null || true
  wait "$client" 2>/dev/null || true
  printf '%-6s %-28s %s\n' "$k" "with it and a client${CLIENT_CPUS:+ on CPU $CLIENT_CPUS}" "$(figures "$work/on-$k.log")"
  printf '%-6s %-28s %s\n' "" "the client received" "$(head -c 400 "$work/client-$k.json")"
done
