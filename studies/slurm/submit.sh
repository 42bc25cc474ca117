#!/bin/bash
# Submit a paquad study to Slurm as an N-task job array plus a dependent analyze job.
#   studies/slurm/submit.sh STUDY.toml N OUT_DIR [extra sbatch options...]
# Prints the two job ids ("ARRAY_ID ANALYZE_ID"). Set PAQUAD to the binary's path if it is not
# on the PATH of the compute nodes (e.g. PAQUAD=$PWD/target/release/paquad).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
STUDY=${1:?usage: submit.sh STUDY N OUT [sbatch options]}
N=${2:?usage: submit.sh STUDY N OUT [sbatch options]}
OUT=${3:?usage: submit.sh STUDY N OUT [sbatch options]}
shift 3
case "$N" in ''|*[!0-9]*|0) echo "submit.sh: N must be a positive integer, got '$N'" >&2; exit 2;; esac
STUDY=$(realpath "$STUDY")
mkdir -p "$OUT"
OUT=$(realpath "$OUT")
export PAQUAD=${PAQUAD:-paquad}
array=$(sbatch --parsable --export=ALL --chdir="$OUT" --array=0-$((N - 1)) "$@" \
  "$here/shard.sbatch" "$STUDY" "$N" "$OUT")
array=${array%%;*}
analyze=$(sbatch --parsable --export=ALL --chdir="$OUT" --dependency=afterok:"$array" "$@" \
  "$here/analyze.sbatch" "$OUT")
analyze=${analyze%%;*}
echo "$array $analyze"
