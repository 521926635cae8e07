#!/usr/bin/env bash
# hoifit on a Slurm cluster: a job array whose task I of N fits shard I/N of a dataset,
#   hoifit batch DATA --cad CAD --out OUT --shard I/N --resume [OPTIONS...]
# (shards are 0-based: shard I holds the videos whose index in sorted order is I modulo N).
#
# Submit from the hoifit checkout (or set HOIFIT to the binary), N tasks numbered 0..N-1;
# options given to sbatch override the #SBATCH lines below:
#
#   sbatch --array=0-31 scripts/slurm-batch.sh DATA_ROOT CAD_ROOT OUT_DIR [hoifit batch options]
#   sbatch --array=0-31%8 ...             at most 8 tasks at a time
#   sbatch --array=0-31 --gres=gpu:1 ...  a GPU per task (the Vulkan backend; see README.md)
#
# DATA_ROOT holds <category>/<video>/ folders (the D3D-HOI layout), CAD_ROOT the processed
# CAD models; extra arguments go to `hoifit batch` as they are (--iters 200, --mask-size 128,
# --categories laptop,oven, --weights ..., --backend cpu; they come last, so they win).
# Relative paths are relative to the directory sbatch was run in. Environment: HOIFIT
# (default: $SLURM_SUBMIT_DIR/build/hoifit), HOIFIT_BACKEND (default auto: Vulkan when the
# node has a device, else the CPU), SHARDS (see below).
#
# Merging: there is nothing to merge. Every task writes into the same OUT_DIR, one folder
# per video (OUT_DIR/<video>/result.json, written atomically); shards never share a video.
# A task that was killed or timed out is simply resubmitted: --resume skips the videos whose
# result.json exists and reads back, e.g. only tasks 3 and 17:
#
#   SHARDS=32 sbatch --array=3,17 scripts/slurm-batch.sh DATA_ROOT CAD_ROOT OUT_DIR
#
# (SHARDS keeps the first submission's shard count N: sbatch passes the environment on).
# Resubmitting the whole array (--array=0-31) works too: finished videos are skipped.
#
# Evaluating, once every task has ended (`hoifit eval` counts and lists the videos without a
# result, so a missing shard shows):
#
#   build/hoifit eval OUT_DIR --data DATA_ROOT --compare paper
#
# or as a job that waits for the array:
#
#   job=$(sbatch --parsable --array=0-31 scripts/slurm-batch.sh DATA_ROOT CAD_ROOT OUT_DIR)
#   sbatch --dependency=afterany:$job --output=eval.md \
#          --wrap "build/hoifit eval OUT_DIR --data DATA_ROOT --compare paper"
#
# A task's exit status is hoifit batch's: 0, 1 when some of its videos failed (each is
# named in the task's log, hoifit-<job>_<task>.out), 2 for bad arguments. Stopped by
# SIGTERM (scancel, or --signal below), hoifit batch stops after its current iteration,
# writes nothing partial, says how many videos are done and ends by the signal (status
# 143); resubmit the task. Slurm's own SIGTERM at the time limit is followed by SIGKILL
# after KillWait (30 s by default), which an iteration of a long video on the CPU may
# outlast, so `--signal=B:TERM@120` asks for it 2 minutes before the limit (B: the batch
# shell, which is hoifit itself after the exec below).
#
#SBATCH --job-name=hoifit
#SBATCH --array=0-9
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=08:00:00
#SBATCH --output=hoifit-%A_%a.out
#SBATCH --signal=B:TERM@120
set -euo pipefail

if [ $# -lt 3 ]; then
  echo "usage: sbatch --array=0-(N-1) $0 DATA_ROOT CAD_ROOT OUT_DIR [hoifit batch options]" >&2
  exit 2
fi
data=$1 cad=$2 out=$3
shift 3

if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "slurm-batch: not a Slurm array task (submit with sbatch --array=0-(N-1); for a try" \
       "without Slurm set SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT)" >&2
  exit 2
fi
# Shard I of N: the array's task id I (0-based) of its task count N, unless SHARDS fixes N
# (a resubmission of some tasks only).
shard=$SLURM_ARRAY_TASK_ID
shards=${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset (Slurm before 17.11?): set SHARDS}}
if [ -z "${SHARDS:-}" ] && [ "${SLURM_ARRAY_TASK_MIN:-0}" != 0 ]; then
  echo "slurm-batch: the array must be numbered from 0 (--array=0-$((shards - 1))), or set SHARDS" >&2
  exit 2
fi
if [ -z "${SHARDS:-}" ] && [ "${SLURM_ARRAY_TASK_STEP:-1}" != 1 ]; then
  echo "slurm-batch: the array must have step 1, or set SHARDS" >&2
  exit 2
fi
# A list with gaps (--array=0-5,10) has 7 tasks numbered up to 10: shard 6 would never run.
if [ -z "${SHARDS:-}" ] && [ -n "${SLURM_ARRAY_TASK_MAX:-}" ] &&
   [ "$SLURM_ARRAY_TASK_MAX" != "$((shards - 1))" ]; then
  echo "slurm-batch: the array must be 0-$((shards - 1)) without gaps (its largest task is" \
       "$SLURM_ARRAY_TASK_MAX), or set SHARDS" >&2
  exit 2
fi
if ! [[ "$shards" =~ ^[1-9][0-9]*$ ]]; then
  echo "slurm-batch: the shard count '$shards' is not a positive integer" >&2
  exit 2
fi
if [ "$shard" -ge "$shards" ]; then
  echo "slurm-batch: task $shard is not below the shard count $shards" >&2
  exit 2
fi

HOIFIT=${HOIFIT:-${SLURM_SUBMIT_DIR:-.}/build/hoifit}
threads=${SLURM_CPUS_PER_TASK:-0}  # 0: all the node's cores
mkdir -p "$out"
echo "slurm-batch: task $shard/$shards on $(hostname): $HOIFIT batch $data --out $out $*"
exec "$HOIFIT" batch "$data" --cad "$cad" --out "$out" --shard "$shard/$shards" --resume \
  --backend "${HOIFIT_BACKEND:-auto}" --threads "$threads" "$@"
