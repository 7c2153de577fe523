#!/usr/bin/env bash
# Fuzz every target: the short, reproducible run of CI, or a timed run (the long run of
# docs/FUZZING.md).
#
#   fuzz/run.sh ci [TARGET...]                         (CI: fixed seed and run count)
#   fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]      (default: 20 s, every target)
#
# The CI mode is deterministic: libFuzzer's seed is fixed (FUZZ_SEED, default 1), each
# target runs a fixed number of inputs (about 10 s here), starts from the checked-in seeds
# only (a fresh corpus-ci/<target>, the seeds given as a sorted list), never re-reads its
# corpus directory (-reload=0: the re-read is timed) and runs with address-space
# randomisation off (setarch -R: libFuzzer's table of compared values holds pointer
# comparisons too, so ASLR alone changed which inputs it tried); the build remaps the
# checkout's path. So a run that passes on one machine passes on every machine with the
# same toolchain, and a CI failure reproduces exactly. A timed run explores differently on
# every machine; it belongs to the long run, not to CI. One thing is left out of the CI
# mode for the same reason: cli_vectors solves with the core methods only
# (CDPR_FUZZ_CORE_ONLY=1), because Clarabel keeps its timers in a HashMap whose random
# keys change the coverage of every run; the timed runs fuzz the reference methods too.
#
# 1. installs what a fresh machine lacks (a C++ compiler for libFuzzer, the nightly
#    toolchain, cargo-fuzz);
# 2. builds every target (cargo fuzz build: release, debug assertions and overflow checks
#    on, sanitizer-coverage instrumentation; no sanitizer by default — every crate of the
#    workspace denies `unsafe_code`, so the findings are panics, aborts, failed assertions,
#    time-outs and out-of-memory; FUZZ_SANITIZER=address adds ASan);
# 3. runs each target for SECONDS_PER_TARGET with the checked-in seeds (fuzz/seeds/<target>,
#    devices/ and scenarios/; session_log's are real session logs and damaged copies, from
#    fuzz/make_log_seeds.sh) and a dictionary, growing fuzz/corpus/<target> (not checked
#    in); any crash fails the script (non-zero exit) and leaves its input in
#    fuzz/artifacts/<target>/.
#
# Logs: fuzz/logs/<target>.log; a summary (executions, exec/s, cov, ft, corpus) is printed
# at the end.
set -euo pipefail
cd "$(dirname "$0")"
here="$(pwd)"
root="$(cd .. && pwd)"

mode=timed
secs="${1:-20}"
if [ "$secs" = ci ]; then mode=ci; fi
shift || true
seed="${FUZZ_SEED:-1}"
all=(device_file scenario_file caspr_model cli_vectors ipc_messages core_solvers session_log link_board link_host)
if [ "$#" -gt 0 ]; then targets=("$@"); else targets=("${all[@]}"); fi
sanitizer="${FUZZ_SANITIZER:-none}"
toolchain="${FUZZ_TOOLCHAIN:-nightly}"

echo "== fuzz: prerequisites"
if ! command -v c++ >/dev/null && ! command -v g++ >/dev/null && ! command -v clang++ >/dev/null; then
  # libfuzzer-sys compiles libFuzzer (C++) with the cc crate.
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  apt-get install -y -qq g++ >/dev/null
fi
if ! rustup run "$toolchain" rustc --version >/dev/null 2>&1; then
  rustup toolchain install "$toolchain" --profile minimal
fi
if ! rustup run "$toolchain" cargo fuzz --version >/dev/null 2>&1; then
  rustup run "$toolchain" cargo install --locked cargo-fuzz
fi
rustup run "$toolchain" rustc --version
rustup run "$toolchain" cargo fuzz --version

fuzz() { rustup run "$toolchain" cargo fuzz "$@"; }

# The checkout's path is compiled into the binaries (panic locations), where libFuzzer's
# table of compared values can see it; remapped, the binaries of one commit are the same
# from any checkout (the ci mode's reproducibility; both modes, so they share one build).
export RUSTFLAGS="${RUSTFLAGS:-} --remap-path-prefix=$root=/cdpr"
echo "== fuzz: build (sanitizer: $sanitizer)"
t0=$(date +%s)
fuzz build -s "$sanitizer"
t1=$(date +%s)
bin="target/$(rustup run "$toolchain" rustc -vV | sed -n 's/^host: //p')/release"
echo "build: $((t1 - t0)) s"

seeds_of() {
  case "$1" in
    device_file) echo "../devices" ;;
    scenario_file) echo "../scenarios" ;;
    *) echo "seeds/$1" ;;
  esac
}
options_of() {
  case "$1" in
    device_file) echo "-dict=dict/device.dict -max_len=16384" ;;
    scenario_file) echo "-dict=dict/scenario.dict -max_len=16384" ;;
    caspr_model) echo "-dict=dict/caspr.dict -max_len=16384" ;;
    cli_vectors) echo "-dict=dict/vector.dict -max_len=256" ;;
    ipc_messages) echo "-max_len=4096" ;;
    core_solvers) echo "-max_len=512" ;;
    # The seeds are real logs of about 30 KiB; libFuzzer's malloc limit (= the RSS limit)
    # catches a reservation beyond 2 GiB as a finding.
    session_log) echo "-max_len=65536" ;;
    link_board | link_host) echo "-max_len=2048" ;;
    *) echo "" ;;
  esac
}
# CI mode only: link_host's BoardLink compares clock readings (its answer deadlines), which
# libFuzzer's table of compared values would record and mutate with; without it the run is
# reproducible (the timed runs keep it).
ci_options_of() {
  case "$1" in
    link_host) echo "-use_cmp=0" ;;
    *) echo "" ;;
  esac
}
# CI mode: inputs per target, about 10 s each on the 2-core development machine.
runs_of() {
  case "$1" in
    device_file) echo 200000 ;;
    scenario_file) echo 80000 ;;
    caspr_model) echo 100000 ;;
    cli_vectors) echo 1000000 ;;
    ipc_messages) echo 120000 ;;
    core_solvers) echo 1000000 ;;
    session_log) echo 20000 ;;
    link_board) echo 20000 ;;
    link_host) echo 100000 ;;
    *) echo 100000 ;;
  esac
}

launch=""
if [ "$mode" = ci ]; then
  # The same environment and relative paths everywhere: the environment and the
  # arguments sit at the top of the stack, and with ASLR off their length moves every
  # stack address that libFuzzer's table of compared values may record.
  launch="env -i PATH=/usr/bin:/bin LC_ALL=C CDPR_FUZZ_CORE_ONLY=1"
  if setarch "$(uname -m)" -R true 2>/dev/null; then
    launch="$launch setarch $(uname -m) -R"
  else
    echo "fuzz: warning: setarch -R is not permitted here; the run is not reproducible"
  fi
fi

mkdir -p logs
failed=()
summary=()
for t in "${targets[@]}"; do
  mkdir -p "artifacts/$t"
  if [ "$mode" = ci ]; then
    corpus="corpus-ci/$t"
    rm -rf "$corpus"
    budget="-runs=$(runs_of "$t") -seed=$seed -reload=0 $(ci_options_of "$t")"
    echo "== fuzz: $t, $(runs_of "$t") inputs, seed $seed"
  else
    corpus="corpus/$t"
    budget="-max_total_time=$secs"
    echo "== fuzz: $t for $secs s"
  fi
  mkdir -p "$corpus"
  # The binaries of the one build above (`cargo fuzz run` would rebuild whenever a source
  # file changed in between).
  # shellcheck disable=SC2046
  if [ "$mode" = ci ]; then
    # The seeds as a list in name order, not as a directory: libFuzzer sorts its initial
    # inputs by size with an unstable sort, so equal-sized seeds would run in the order the
    # file system lists them, which differs between file systems (and so did the runs).
    seeds=(-seed_inputs="$(find "$(seeds_of "$t")" -type f | LC_ALL=C sort | paste -sd, -)")
  else
    seeds=("$(seeds_of "$t")")
  fi
  if $launch "$bin/$t" -artifact_prefix="artifacts/$t/" \
    $budget -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    $(options_of "$t") "$corpus" "${seeds[@]}" >"logs/$t.log" 2>&1; then
    status=ok
  else
    status=FAILED
    failed+=("$t")
    tail -n 60 "logs/$t.log"
    echo "reproduce: cd fuzz && cargo +$toolchain fuzz run -s $sanitizer $t artifacts/$t/<crash-file>"
    echo "minimize:  cd fuzz && cargo +$toolchain fuzz tmin -s $sanitizer $t artifacts/$t/<crash-file>"
  fi
  last=$(grep -E '^#[0-9]+' "logs/$t.log" | tail -n 1 || true)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "logs/$t.log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "logs/$t.log" | tail -n 1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "logs/$t.log" | tail -n 1)
  line="$t: $status, ${execs:-?} executions, ${rate:-?} exec/s, peak RSS ${rss:-?} MB | $last"
  echo "$line"
  summary+=("$line")
done

if [ "$mode" = ci ]; then per="fixed runs, seed $seed"; else per="$secs s per target"; fi
echo "== fuzz: summary ($per, build $((t1 - t0)) s, total $(($(date +%s) - t0)) s)"
printf '%s\n' "${summary[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
  echo "fuzz: crashes in: ${failed[*]} (inputs in fuzz/artifacts/)"
  exit 1
fi
