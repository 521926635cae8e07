#!/usr/bin/env bash
# Runs one libFuzzer target for a while: run-fuzzer.sh BINARY SECONDS SEED_DIR WORK_DIR.
# New inputs go to WORK_DIR (never into the seed corpus in the source tree); a crash leaves
# its input in WORK_DIR and fails (add it to the seed corpus as a regression input).
set -euo pipefail
bin=$1 seconds=$2 seeds=$3 work=$4
mkdir -p "$work"
cd "$work"
exec "$bin" -max_total_time="$seconds" -seed=1 -timeout=10 -rss_limit_mb=2048 \
  -print_final_stats=1 "$work" "$seeds"
