#!/usr/bin/env bash
# The merge of a hart sweep, after its array (`hart sweep submit` adds
# --dependency=afterany:ARRAY_JOB, so that it runs, and reports the gaps, when tasks failed):
#
#   sbatch --dependency=afterany:ARRAY_JOB tools/slurm/sweep_merge.sbatch DIR
#SBATCH --job-name=hart-sweep-merge
#SBATCH --output=hart-sweep-merge-%j.out
set -euo pipefail
HART=${HART:-hart}
dir=${1:?usage: sweep_merge.sbatch SWEEP_DIR}
exec "$HART" sweep merge "$dir"
