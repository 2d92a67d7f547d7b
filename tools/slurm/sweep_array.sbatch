#!/usr/bin/env bash
# One shard of a planned hart sweep (points or a render's frame ranges) per Slurm array task.
# `hart sweep submit DIR --slurm` submits it; by hand, for N shards of J points at a time:
#
#   sbatch --array=0-$((N - 1)) --cpus-per-task=J tools/slurm/sweep_array.sbatch DIR N J
#
# A task's points already done are skipped, so a cancelled or failed task is resubmitted as
# `sbatch --array=I ... DIR N J` (or the whole array again).
#SBATCH --job-name=hart-sweep
#SBATCH --output=hart-sweep-%A_%a.out
set -euo pipefail
HART=${HART:-hart}
dir=${1:?usage: sweep_array.sbatch SWEEP_DIR [SHARDS] [JOBS]}
shards=${2:-${SLURM_ARRAY_TASK_COUNT:?not an array task: sbatch --array=0-N-1}}
jobs=${3:-${SLURM_CPUS_PER_TASK:-1}}
echo "hart sweep: array job ${SLURM_ARRAY_JOB_ID:-?} task ${SLURM_ARRAY_TASK_ID:?not an array task} on $(hostname)"
exec "$HART" sweep run "$dir" --shard "$SLURM_ARRAY_TASK_ID/$shards" --jobs "$jobs"
