#!/usr/bin/env bash
# hoifit backend comparison (issue 5 §2): the same synthetic benchmark videos fitted with the
# CPU backend and with the Vulkan backend, and per video whether the two chose the same
# combination (model, part, hand, contact vertex) and how far apart their energies and fitted
# parameters are.
#
# usage: scripts/compare-backends.sh [--videos N] [--categories LIST|all] [--mask-size M]
#                                    [--iters N] [--seed S] [--device N] [--out DIR]
#   --videos N       videos per category (default 1)
#   --categories L   comma-separated categories (default all nine)
#   --mask-size M    mask term resolution, a divisor of 256 (default 64: lavapipe is slow)
#   --iters N        Adam iterations (default 200)
#   --seed S         the benchmark's seed (default 1, the accuracy benchmark's)
#   --device N       the Vulkan device (default: hoifit's choice, HOIFIT_DEVICE)
#   --out DIR        where everything goes (default ./compare-backends/): DIR/data (the
#                    videos), DIR/cpu and DIR/vulkan (the results)
# Environment: HOIFIT, the hoifit binary (default: build/hoifit of this checkout).
# Paths are relative to the current directory.
#
# Prints a table: per video the two winners, the relative difference of their selection
# energies, and the differences in rotation (degrees), translation (cm), dimensions (cm,
# largest axis) and part motion (largest over the frames, in the motion's unit). Exit
# status 0 when every video has the same winner on both backends, 1 when one differs, 2 on
# bad options. A re-run with the same options goes on where the fits stopped (--resume).
# Needs jq.
set -euo pipefail

HOIFIT=${HOIFIT:-$(dirname "$0")/../build/hoifit}
# shellcheck source-path=SCRIPTDIR source=lib.sh
. "$(dirname "$0")/lib.sh"
videos=1
categories=all
mask_size=64
iters=200
seed=1
device=""
out="compare-backends"

while [ $# -gt 0 ]; do
  case "$1" in --help | -h) hoifit_usage 0 ;; esac
  [ $# -ge 2 ] || { echo "compare-backends: $1 needs a value" >&2; hoifit_usage; }
  case "$1" in
    --videos) videos=$2 ;;
    --categories) categories=$2 ;;
    --mask-size) mask_size=$2 ;;
    --iters) iters=$2 ;;
    --seed) seed=$2 ;;
    --device) device=$2 ;;
    --out) out=$2 ;;
    *) echo "compare-backends: unknown option $1" >&2; hoifit_usage ;;
  esac
  shift 2
done
[ -x "$HOIFIT" ] || { echo "compare-backends: no $HOIFIT (run scripts/setup.sh, or set HOIFIT)" >&2; exit 2; }
command -v jq >/dev/null || { echo "compare-backends: needs jq (scripts/setup.sh installs it)" >&2; exit 2; }

data=$out/data
mkdir -p "$out"
# shellcheck disable=SC2086  # the stamp is the argument list
hoifit_benchmark "$data" synth --preset d3d --categories $categories --videos $videos --seed $seed

# Fits every video with backend $1 into $out/$1 (resuming a run with the same options).
fit() {
  local backend=$1 results=$out/$1
  local options=(--backend "$backend" --iters "$iters" --mask-size "$mask_size" --categories "$categories")
  [ -z "$device" ] || [ "$backend" = cpu ] || options+=(--device "$device")
  local start=$SECONDS status=0
  hoifit_batch "$data" "$results" "${options[@]}" --quiet || status=$?
  if [ "$status" -gt 1 ]; then
    echo "compare-backends: hoifit batch --backend $backend failed (status $status)" >&2
    exit "$status"
  fi
  echo "   $((SECONDS - start)) s"
}
fit cpu
fit vulkan

# One line per video: the winners and the differences (jq over the two result files).
compare='
  def winner: .chosen | "\(.cad_id)/\(.part)/\(.hand)/\(.contact_vertex)";
  def maxabs(a; b): [a, b] | transpose | map(.[0] - .[1] | fabs) | max;
  def angle(a; b):  # the angle of a^T b, degrees
    ([range(3)] | map(. as $i | [range(3)] | map(a[.][$i] * b[.][$i]) | add) | add) as $tr
    | ((($tr - 1) / 2) | if . > 1 then 1 elif . < -1 then -1 else . end | acos) * 180 / 3.141592653589793;
  .[0] as $c | .[1] as $v
  | [$c.video, ($c | winner), ($v | winner),
     (if ($c | winner) == ($v | winner) then "same" else "DIFFERENT" end),
     (($c.chosen.energy - $v.chosen.energy) | fabs) / ($c.chosen.energy | fabs),
     angle($c.object.rotation; $v.object.rotation),
     maxabs($c.object.translation_cm; $v.object.translation_cm),
     maxabs($c.object.dimensions_cm; $v.object.dimensions_cm),
     maxabs($c.part_motion; $v.part_motion), $c.motion_unit]
  | @tsv'
echo
echo "| video | cpu winner (model/part/hand/vertex) | vulkan winner | | energy rel. diff | rotation deg | translation cm | dimensions cm | motion |"
echo "|---|---|---|---|---|---|---|---|---|"
same=0 different=0 missing=0
# Every video of the set: one whose fit failed on either backend counts as missing.
for video in "$data"/videos/*/*/; do
  [ -d "$video" ] || continue
  name=$(basename "$video")
  result=$out/cpu/$name/result.json other=$out/vulkan/$name/result.json
  if [ ! -e "$result" ] || [ ! -e "$other" ]; then
    cpu_state="(fitted)" vulkan_state="(fitted)"
    [ -e "$result" ] || cpu_state="(no result)"
    [ -e "$other" ] || vulkan_state="(no result)"
    echo "| $name | $cpu_state | $vulkan_state | | | | | | |"
    missing=$((missing + 1))
    continue
  fi
  line=$(jq -s -r "$compare" "$result" "$other" |
    awk -F'\t' '{printf "| %s | %s | %s | %s | %.2g | %.3g | %.3g | %.3g | %.3g %s |", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10}') ||
    line="| $name | (jq could not compare the two results) | | DIFFERENT | | | | | |"
  echo "$line"
  case "$line" in *DIFFERENT*) different=$((different + 1)) ;; *) same=$((same + 1)) ;; esac
done
echo
echo "same winner: $same, different: $different, without a result on either backend: $missing"
echo "device: $(jq -r .device "$(ls "$out"/vulkan/*/result.json | head -1)" 2>/dev/null || echo '?')"
[ "$different" -eq 0 ] && [ "$missing" -eq 0 ]
