#!/usr/bin/env bash
# hoifit accuracy benchmark (issue 6 §4): the synthetic benchmark fitted twice and evaluated
# against its ground truth with the paper's metrics (Table 2), the paper's numbers beside.
#
#   1. `hoifit synth`: N videos of each of the 9 categories, d3d preset (estimated-looking
#      inputs: 2D noise, palm off the contact, no person in an occasional frame), fixed seed,
#      with their procedural CAD library (several models per category, so the model must be
#      chosen: the table's CAD accuracy);
#   2. `hoifit batch` with the default weights (the human-object terms on), then
#      `hoifit eval --compare paper`;
#   3. the ablation without the human-object terms: the same batch with the orientation
#      (facing), contact and depth weights 0 (`--weights facing=0,contact=0,depth=0`), and
#      its evaluation. The person still sets the initial pose (`--init auto`) unless
#      `--ablation-init reference` is given, which drops the last use of the person.
#
# usage: scripts/bench-accuracy.sh [--videos N] [--backend auto|cpu|vulkan] [--out DIR]
#                                  [--mask-size M] [--iters N] [--categories LIST|all]
#                                  [--seed S] [--ablation-init auto|reference]
#   --videos N       videos per category (default 3: 27 videos)
#   --backend B      hoifit's backend (default auto: Vulkan when a device exists, else CPU)
#   --out DIR        where everything goes (default ./bench-accuracy/):
#                      DIR/data/videos/<category>/<video>/, DIR/data/cad/  the benchmark
#                      DIR/results-hoi/<video>/result.json                 with the HOI terms
#                      DIR/results-no-hoi/<video>/result.json              without
#                      DIR/eval-hoi.md, DIR/eval-no-hoi.md (+ .json)       the tables
#   --mask-size M    mask term resolution, a divisor of 256 (default 256; smaller is faster, coarser)
#   --iters N        Adam iterations (default 200, the paper's)
#   --categories L   comma-separated categories (default all nine; fewer for a quick look)
#   --seed S         the benchmark's seed (default 1)
#   --ablation-init  the ablation's initialisation (default auto, as the main run)
# Environment: HOIFIT, the hoifit binary (default: build/hoifit of this checkout).
# Paths are relative to the current directory.
#
# Re-running with the same options reuses the benchmark and goes on where the fits stopped
# (`hoifit batch --resume`); other options start the affected step afresh. The fits are the
# long part: every video searches all its category's combinations (24-72) x frames (20-40)
# for 200 iterations; on a 2-core machine without GPU that is hours at full size (use
# --mask-size 64 or a GPU).
# Exit status: 0; 1 when a video's fit failed (after the tables, which list it); 2 for bad
# options; hoifit batch's own otherwise (130 or 143 when it was interrupted: run again).
set -euo pipefail

HOIFIT=${HOIFIT:-$(dirname "$0")/../build/hoifit}
# shellcheck source-path=SCRIPTDIR source=lib.sh
. "$(dirname "$0")/lib.sh"
videos=3
backend=auto
out=bench-accuracy
mask_size=""
iters=200
categories=all
seed=1
ablation_init=auto

while [ $# -gt 0 ]; do
  case "$1" in --help | -h) hoifit_usage 0 ;; esac
  [ $# -ge 2 ] || { echo "bench-accuracy: $1 needs a value" >&2; hoifit_usage; }
  case "$1" in
    --videos) videos=$2 ;;
    --backend) backend=$2 ;;
    --out) out=$2 ;;
    --mask-size) mask_size=$2 ;;
    --iters) iters=$2 ;;
    --categories) categories=$2 ;;
    --seed) seed=$2 ;;
    --ablation-init) ablation_init=$2 ;;
    *) echo "bench-accuracy: unknown option $1" >&2; hoifit_usage ;;
  esac
  shift 2
done
case "$ablation_init" in auto | reference) ;; *) echo "bench-accuracy: --ablation-init must be auto or reference" >&2; exit 2 ;; esac
[ -x "$HOIFIT" ] || { echo "bench-accuracy: no $HOIFIT (run scripts/setup.sh, or set HOIFIT)" >&2; exit 2; }

data=$out/data
mkdir -p "$out"

# 1. The benchmark, generated again only when its options changed (same seed, same bytes).
synth_stamp="synth --preset d3d --categories $categories --videos $videos --seed $seed"
# shellcheck disable=SC2086  # the stamp is the argument list
hoifit_benchmark "$data" $synth_stamp

# Runs `hoifit batch` into $1 with the extra options $2..., resuming a run with the same
# options and starting afresh otherwise; exit status 1 (some videos failed) is reported and
# left to the evaluation, which counts and lists the failures, and the script then ends
# with status 1 after the tables (a benchmark whose every fit failed prints tables of
# failures and must not pass for a result).
failed_runs=()
fit() {
  local results=$1
  shift
  local options=(--backend "$backend" --iters "$iters" --categories "$categories" "$@")
  [ -z "$mask_size" ] || options+=(--mask-size "$mask_size")
  local status=0
  hoifit_batch "$data" "$results" "${options[@]}" || status=$?
  if [ "$status" -eq 1 ]; then
    echo "bench-accuracy: some videos of $results failed (listed in its table)" >&2
    failed_runs+=("$results")
  elif [ "$status" -ne 0 ]; then
    echo "bench-accuracy: hoifit batch failed (status $status)" >&2
    exit "$status"
  fi
}

# Evaluates $1 into $2.md and $2.json.
evaluate() {
  "$HOIFIT" eval "$1" --data "$data/videos" --compare paper >"$2.md"
  "$HOIFIT" eval "$1" --data "$data/videos" --format json >"$2.json"
}

start=$SECONDS
fit "$out/results-hoi"
evaluate "$out/results-hoi" "$out/eval-hoi"
hoi_s=$((SECONDS - start))
start=$SECONDS
fit "$out/results-no-hoi" --weights facing=0,contact=0,depth=0 --init "$ablation_init"
evaluate "$out/results-no-hoi" "$out/eval-no-hoi"
no_hoi_s=$((SECONDS - start))

echo
echo "## With the human-object terms (default weights; fits and evaluation ${hoi_s} s)"
echo
cat "$out/eval-hoi.md"
echo
echo "## Without them (facing=0, contact=0, depth=0, --init $ablation_init; ${no_hoi_s} s)"
echo
cat "$out/eval-no-hoi.md"
echo
echo "benchmark: $data ($synth_stamp)"
echo "results:   $out/results-hoi, $out/results-no-hoi"
echo "tables:    $out/eval-hoi.md, $out/eval-no-hoi.md (and .json)"
if [ "${#failed_runs[@]}" -gt 0 ]; then
  echo "bench-accuracy: videos failed in ${failed_runs[*]} (the tables' Failures list them)" >&2
  exit 1
fi
