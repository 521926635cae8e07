#!/usr/bin/env bash
# hoifit fuzzing: fuzz.sh [SECONDS] [TARGET...] builds the libFuzzer targets (only what
# changed) and runs each for SECONDS (default 60), one after the other, then reports pass
# or crash per target; the exit status is 1 when any target crashed, leaked, timed out or
# ran out of memory. TARGETs (e.g. urdf body_json) limit the run to those; the targets are
# listed in build/fuzz/targets.txt (CMakeLists.txt's fuzz section).
#
# Inputs found go to build/fuzz/work_<target>/corpus (shared with ctest's short runs, so
# they accumulate), a failing input to build/fuzz/work_<target>/crash-<sha1> (or leak-,
# timeout-, oom-), kept; each failure's reproduce command is printed. A crash becomes a
# regression input: tests/fuzz/corpus/<target>/crash_<what> and a test in
# tests/test_fuzz_regressions.cpp. Needs clang and libclang-rt-14-dev (scripts/setup.sh
# installs them). HOIFIT_BUILD_DIR picks the build directory (default build);
# HOIFIT_FUZZ_SEED libFuzzer's seed (default 0: a new one each run, printed in the log).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
[[ "$seconds" =~ ^[1-9][0-9]*$ ]] || { echo "usage: scripts/fuzz.sh [SECONDS] [TARGET...]" >&2; exit 2; }
shift $(($# > 0 ? 1 : 0))

build=${HOIFIT_BUILD_DIR:-build}
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DHOIFIT_WERROR=ON >/dev/null
fi
cmake "$build" >/dev/null  # pick up new targets and sources
list=$build/fuzz/targets.txt
[ -f "$list" ] || { echo "fuzz: $list missing: libFuzzer not found, or HOIFIT_FUZZ=OFF (see CMakeLists.txt)" >&2; exit 1; }
mapfile -t all < "$list"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all[@]}")
for t in "${targets[@]}"; do
  printf '%s\n' "${all[@]}" | grep -qx -- "$t" || { echo "fuzz: unknown target '$t' (${all[*]})" >&2; exit 2; }
done
cmake --build "$build" -j "$(nproc)" --target "${targets[@]/#/fuzz_}"

export HOIFIT_FUZZ_SEED=${HOIFIT_FUZZ_SEED:-0}
fuzz_dir=$(cd "$build/fuzz" && pwd)
failed=0
summary=()
for t in "${targets[@]}"; do
  work=$fuzz_dir/work_$t
  mkdir -p "$work"
  log=$work/fuzz.log
  stamp=$work/.started
  touch "$stamp"
  dict=()
  [ ! -f "tests/fuzz/dict/$t.dict" ] || dict=("$PWD/tests/fuzz/dict/$t.dict")
  echo "fuzz: $t for ${seconds}s (log $log)"
  status=0
  scripts/run-fuzzer.sh "$fuzz_dir/fuzz_$t" "$seconds" "$PWD/tests/fuzz/corpus/$t" "$work" "${dict[@]}" \
    >"$log" 2>&1 || status=$?
  # What this run left: crash-, leak-, timeout-, oom- files newer than the stamp.
  mapfile -t found < <(find "$work" -maxdepth 1 -type f -newer "$stamp" \
                         \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \))
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  seed=$(sed -n 's/^INFO: Seed: *//p' "$log" | head -1)
  if [ "$status" -eq 0 ] && [ ${#found[@]} -eq 0 ]; then
    summary+=("PASS   $t (${runs:-?} runs, seed ${seed:-?})")
  else
    failed=1
    summary+=("FAIL   $t (exit $status, seed ${seed:-?}; log $log)")
    grep -m 3 -E '^(==[0-9]+==ERROR|SUMMARY|fuzz: bad error)|what\(\)' "$log" | sed 's/^/         /' || true
    for f in "${found[@]}"; do
      summary+=("       input $f  (reproduce: $fuzz_dir/fuzz_$t $f)")
    done
  fi
done
echo
echo "fuzz: ${seconds}s per target"
printf '  %s\n' "${summary[@]}"
exit "$failed"
