#!/usr/bin/env bash
# Writes the seed logs of the `session_log` fuzz target (fuzz/seeds/session_log/): real
# lockstep sessions, short so that the fuzzer stays fast, then their damaged copies
# of the first (examples/make_seeds.rs: a flipped bit in the compressed messages, in the
# chunk's declared size, in its CRC and in a record length; the log cut in its chunk of
# messages).
#
#   fuzz/make_log_seeds.sh
#
# Lockstep sessions are deterministic, so the logs repeat exactly for the same code.
set -euo pipefail
cd "$(dirname "$0")/.."
out="fuzz/seeds/session_log"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cargo build -p cli
run() {
  local name="$1"
  shift
  target/debug/cdpr session --lockstep --seed 1 --out "$tmp/$name" "$@" >/dev/null
  cp "$tmp/$name/session.mcap" "$out/$name.mcap"
}
mkdir -p "$out"
rm -f "$out"/*
# Short, so that the fuzzer stays fast: about 30 KiB each, mostly the metadata (the device
# and scenario files) and the schemas, then one chunk of messages.
run lockstep-sophia4 --device sophia4 --duration 0.1 --rate 100
run lockstep-wrist --device wrist-cdwp --duration 0.02
(cd fuzz && cargo +nightly run --release --example make_seeds)
ls -l "$out"
