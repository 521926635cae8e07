#!/usr/bin/env bash
# usage: scripts/check-memory.sh [--frames 200] [--combinations 128] [--iters 2]
#                               [--limit-mb 4096] [--mask-size N] [--work DIR]
#
# Issue 7's resource bound: a 200-frame video searched over at least 128 combinations runs
# on the CPU path within 4 GiB, and `hoifit fit` reports its peak (result.json
# timing.peak_rss_mb). Too slow for ctest (minutes on 2 cores), so a script of its own:
#  1. `hoifit synth` writes one d3d storage_prismatic video of FRAMES frames (the category
#     with the most combinations per CAD model: 24);
#  2. its CAD library is copied under new ids (9001 -> 9101, ...) as many times as it takes
#     to reach COMBINATIONS (the synthetic library alone has 72);
#  3. `hoifit fit --backend cpu --iters ITERS` searches every combination, under
#     /usr/bin/time -v when it is installed (Debian package time);
#  4. checks that result.json counts at least COMBINATIONS combinations over FRAMES frames
#     and that its timing.peak_rss_mb, and /usr/bin/time's maximum resident set size, are
#     below LIMIT_MB; prints the figures. Exit status 1 when a check fails.
# ITERS (default 2) keeps the run short; the mask size is the fit's default (the video's,
# 256 px) unless --mask-size is given. DIR keeps the data and the result (default: a
# temporary folder, removed at the end).
# Environment: HOIFIT (the binary, as the other scripts; HOIFIT_BIN, its old name, still works;
# default build/hoifit, built by scripts/setup.sh when missing).
set -euo pipefail
caller_dir=$PWD
cd "$(dirname "$0")/.."

frames=200 combinations=128 iters=2 limit_mb=4096 mask_size="" work=""
while [ $# -gt 0 ]; do
  if [[ "$1" != -h && "$1" != --help && $# -lt 2 ]]; then
    echo "check-memory: $1 needs a value (see --help)" >&2
    exit 2
  fi
  case "$1" in
    --frames) frames=$2; shift 2 ;;
    --combinations) combinations=$2; shift 2 ;;
    --iters) iters=$2; shift 2 ;;
    --limit-mb) limit_mb=$2; shift 2 ;;
    --mask-size) mask_size=$2; shift 2 ;;
    --work) work=${2:?--work needs a folder}; shift 2
      [[ "$work" = /* ]] || work=$caller_dir/$work ;;  # relative to where it was called
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) echo "check-memory: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for n in "$frames" "$combinations" "$iters" "$limit_mb" ${mask_size:+"$mask_size"}; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "check-memory: '$n' is not a positive integer" >&2; exit 2; }
done

bin=${HOIFIT:-${HOIFIT_BIN:-build/hoifit}}
[ -x "$bin" ] || scripts/setup.sh
if [ -z "$work" ]; then
  work=$(mktemp -d "${TMPDIR:-/tmp}/hoifit-check-memory.XXXXXX")
  trap 'rm -rf "$work"' EXIT
else
  mkdir -p "$work"
fi

category=storage_prismatic
echo "check-memory: synthesising a $frames-frame $category video in $work/data"
rm -rf "$work/data" "$work/out"
"$bin" synth --out "$work/data" --preset d3d --categories "$category" --frames "$frames" --seed 1 >/dev/null
video=$(find "$work/data/videos/$category" -mindepth 1 -maxdepth 1 -type d | head -1)
cad=$work/data/cad/$category
mapfile -t ids < <(find "$cad" -mindepth 1 -maxdepth 1 -type d -printf '%f\n' | sort)
# 24 combinations per synthetic storage_prismatic model (2 hands x its contact vertices);
# result.json's count is checked below in any case.
copies=$(( (combinations + 24 * ${#ids[@]} - 1) / (24 * ${#ids[@]}) - 1 ))
for ((c = 1; c <= copies; ++c)); do
  for id in "${ids[@]}"; do cp -r "$cad/$id" "$cad/$((id + 100 * c))"; done
done

args=(fit "$video" --cad "$work/data/cad" --out "$work/out" --backend cpu --iters "$iters" --quiet)
[ -z "$mask_size" ] || args+=(--mask-size "$mask_size")
echo "check-memory: $bin ${args[*]}"
time_log=$work/time.txt
start=$(date +%s)
status=0
if [ -x /usr/bin/time ]; then
  /usr/bin/time -v -o "$time_log" "$bin" "${args[@]}" || status=$?
else
  echo "check-memory: /usr/bin/time not installed (package time): only timing.peak_rss_mb is checked"
  "$bin" "${args[@]}" || status=$?
fi
[ "$status" -eq 0 ] || { echo "check-memory: FAIL: hoifit fit exited with status $status"; exit 1; }
seconds=$(( $(date +%s) - start ))

result=$work/out/$(basename "$video")/result.json
# result.json is written with two-space indentation, one key per line.
field() { sed -n "/\"timing\": {/,/}/s/.*\"$1\": *\([0-9.eE+-]*\).*/\1/p" "$result"; }
found_combinations=$(field combinations)
found_frames=$(field frames)
peak_mb=$(field peak_rss_mb)
for value in "$found_combinations" "$found_frames" "$peak_mb"; do
  [[ "$value" =~ ^[0-9]+([.][0-9]+)?([eE][-+]?[0-9]+)?$ ]] || {
    echo "check-memory: FAIL: cannot read timing.combinations, frames and peak_rss_mb from $result" >&2
    exit 1
  }
done
failed=0
echo "check-memory: $found_combinations combinations x $found_frames frames, $iters iterations, $seconds s"
if [ "$found_combinations" -lt "$combinations" ] || [ "$found_frames" -ne "$frames" ]; then
  echo "check-memory: FAIL: expected >= $combinations combinations over $frames frames"
  failed=1
fi
if awk -v p="$peak_mb" -v l="$limit_mb" 'BEGIN { exit !(p < l) }'; then
  echo "check-memory: timing.peak_rss_mb $peak_mb MB < $limit_mb MB: ok"
else
  echo "check-memory: FAIL: timing.peak_rss_mb $peak_mb MB >= $limit_mb MB"
  failed=1
fi
if [ -f "$time_log" ]; then
  rss_kb=$(sed -n 's/.*Maximum resident set size (kbytes): *//p' "$time_log")
  rss_mb=$(awk -v k="$rss_kb" 'BEGIN { printf "%.1f", k / 1024 }')
  if awk -v p="$rss_mb" -v l="$limit_mb" 'BEGIN { exit !(p < l) }'; then
    echo "check-memory: /usr/bin/time maximum resident set size $rss_mb MB < $limit_mb MB: ok"
  else
    echo "check-memory: FAIL: /usr/bin/time maximum resident set size $rss_mb MB >= $limit_mb MB"
    failed=1
  fi
fi
exit "$failed"
