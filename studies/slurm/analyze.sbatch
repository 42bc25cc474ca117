#!/bin/bash
# Combine the shards of a study into the final tables, report and plots.
#   sbatch --dependency=afterok:ARRAY_JOB_ID studies/slurm/analyze.sbatch OUT_DIR
#SBATCH --job-name=paquad-analyze
#SBATCH --cpus-per-task=1
#SBATCH --output=paquad-analyze-%j.out
set -euo pipefail
OUT=${1:?usage: analyze.sbatch OUT}
PAQUAD=${PAQUAD:-paquad}
exec "$PAQUAD" analyze "$OUT" --quiet
