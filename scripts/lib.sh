# shellcheck shell=bash
# hoifit's benchmark scripts' shared parts (sourced by bench-accuracy.sh and
# compare-backends.sh; not run on its own). Uses $HOIFIT, the hoifit binary.

# hoifit_usage [STATUS]: prints the sourcing script's usage comment (from "# usage:" to
# "# Environment") on stdout for status 0, else on stderr, and exits with STATUS (default 2).
hoifit_usage() {
  local text
  text=$(sed -n '/^# usage:/,/^# Environment/p' "$0" | sed 's/^# \{0,1\}//')
  if [ "${1:-2}" -eq 0 ]; then echo "$text"; else echo "$text" >&2; fi
  exit "${1:-2}"
}

# hoifit_benchmark DATA SYNTH_ARGS...: `hoifit SYNTH_ARGS... --out DATA`, unless DATA/.stamp
# says DATA holds that benchmark already (the same arguments give the same bytes).
hoifit_benchmark() {
  local data=$1
  shift
  local stamp="$*"
  if [ "$(cat "$data/.stamp" 2>/dev/null || true)" != "$stamp" ]; then
    rm -rf "$data"
    echo "== $stamp"
    "$HOIFIT" "$@" --out "$data"
    echo "$stamp" >"$data/.stamp"
  fi
}

# hoifit_batch DATA RESULTS OPTIONS...: `hoifit batch` over DATA's videos and CAD library into
# RESULTS with OPTIONS, going on where a run with the same options over the same benchmark
# stopped (--resume; RESULTS/.stamp records both) and starting afresh otherwise. Returns
# hoifit batch's exit status (1: some videos failed).
hoifit_batch() {
  local data=$1 results=$2
  shift 2
  local stamp
  stamp="$* $(cat "$data/.stamp")"
  if [ "$(cat "$results/.stamp" 2>/dev/null || true)" != "$stamp" ]; then
    rm -rf "$results"
    mkdir -p "$results"
    echo "$stamp" >"$results/.stamp"
  fi
  echo "== batch $* -> $results"
  "$HOIFIT" batch "$data/videos" --cad "$data/cad" --out "$results" --resume "$@"
}
