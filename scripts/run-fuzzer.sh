#!/usr/bin/env bash
# Runs one libFuzzer target for a while: run-fuzzer.sh BINARY SECONDS SEED_DIR WORK_DIR [DICT].
# New inputs go to WORK_DIR/corpus (never into the seed corpus in the source tree); a crash,
# leak, timeout or out-of-memory leaves its input in WORK_DIR (crash-<sha1>, leak-..., ...)
# and fails: reproduce it with `BINARY WORK_DIR/crash-<sha1>`, then add it to the seed
# corpus and to tests/test_fuzz_regressions.cpp as a regression input. DICT is a libFuzzer
# dictionary (tests/fuzz/dict/). HOIFIT_FUZZ_SEED sets libFuzzer's random seed (default 1,
# so that ctest runs repeat; 0 picks a new one each run).
set -euo pipefail
bin=$1 seconds=$2 seeds=$3 work=$4 dict=${5:-}
mkdir -p "$work/corpus"
cd "$work"
args=(-max_total_time="$seconds" -seed="${HOIFIT_FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2048
      -print_final_stats=1 -artifact_prefix="$work/")
[ -z "$dict" ] || args+=(-dict="$dict")
exec "$bin" "${args[@]}" "$work/corpus" "$seeds"
