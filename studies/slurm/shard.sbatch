#!/bin/bash
# One shard of a paquad study per array task.
#   sbatch --array=0-$((N-1)) studies/slurm/shard.sbatch STUDY.toml N OUT_DIR
# Every task evaluates the K-th of N deterministic slices of the design (K = the array task id)
# and writes only its own files under OUT_DIR/records/ (OUT_DIR on a file system all nodes
# share). A task that is requeued or resubmitted continues where it stopped (--resume).
#SBATCH --job-name=paquad-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=paquad-shard-%A_%a.out
set -euo pipefail
STUDY=${1:?usage: shard.sbatch STUDY N OUT}
N=${2:?usage: shard.sbatch STUDY N OUT}
OUT=${3:?usage: shard.sbatch STUDY N OUT}
PAQUAD=${PAQUAD:-paquad}
K=${SLURM_ARRAY_TASK_ID:?not running as a Slurm array task}
exec "$PAQUAD" run "$STUDY" --shard "$K/$N" --out "$OUT" --resume --quiet \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
