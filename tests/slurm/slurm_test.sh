#!/usr/bin/env bash
# The sharded-study test on a real single-node Slurm cluster (issue 6).
#   tests/slurm/slurm_test.sh [PAQUAD_BINARY] [STUDY] [N]
# Installs Slurm and munge from Debian's packages, starts munged, slurmctld and slurmd on this
# machine, submits STUDY as an N-task job array plus the dependent analyze job
# (studies/slurm/submit.sh), and checks that every output table is bit-identical to a
# single-process run. Needs root and apt-get; says SKIPPED and exits 0 otherwise.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
PAQUAD=$(realpath "${1:-$root/target/release/paquad}")
STUDY=$(realpath "${2:-$root/studies/slurm/cluster-demo.toml}")
N=${3:-4}
source "$root/tests/slurm/cluster.sh"

if ! slurm_can_run; then
  echo "slurm test: SKIPPED (needs root and apt-get to install Slurm)"
  exit 0
fi
[ -x "$PAQUAD" ] || { echo "slurm test: no paquad binary at $PAQUAD (build it first)" >&2; exit 1; }

work=$(mktemp -d /tmp/paquad-slurm.XXXXXX)
cleanup() { slurm_stop; }
trap cleanup EXIT
t0=$(date +%s.%N)
slurm_install
slurm_start
t1=$(date +%s.%N)

# The reference: one process.
r0=$(date +%s.%N)
"$PAQUAD" run "$STUDY" --out "$work/single" --quiet
r1=$(date +%s.%N)

# The cluster run.
s0=$(date +%s.%N)
read -r array analyze < <(PAQUAD="$PAQUAD" "$root/studies/slurm/submit.sh" "$STUDY" "$N" "$work/sharded")
echo "slurm test: submitted array job $array (N = $N) and analyze job $analyze"
state=""
for _ in $(seq 1 600); do
  state=$(scontrol -o show job "$analyze" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | head -n 1 | cut -d= -f2 || true)
  case "$state" in
    COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED) break;;
  esac
  # The analyze job never starts if a shard fails (afterok): detect that too.
  if scontrol -o show job "$array" 2>/dev/null | grep -q 'JobState=FAILED'; then state=SHARD_FAILED; break; fi
  sleep 0.5
done
s1=$(date +%s.%N)
scontrol -o show job "$array" | grep -o 'ArrayTaskId=[0-9]* .*JobState=[A-Z_]*' | sed 's/ .*JobState=/ /' || true
if [ "$state" != COMPLETED ]; then
  echo "slurm test: analyze job ended in state '${state:-unknown}'" >&2
  cat "$work"/sharded/paquad-*.out >&2 2>/dev/null || true
  echo "slurm test: 0 passed, 1 failed"
  exit 1
fi

fail=0
for f in samples.csv samples.parquet coefficients.csv accuracy.csv sensitivity.csv design_variables.csv report.md; do
  if cmp -s "$work/single/$f" "$work/sharded/$f"; then
    echo "slurm test: $f identical"
  else
    echo "slurm test: $f DIFFERS between the single-process and the Slurm run" >&2
    fail=1
  fi
done
python3 - "$t0" "$t1" "$r0" "$r1" "$s0" "$s1" <<'PY'
import sys
t0, t1, r0, r1, s0, s1 = map(float, sys.argv[1:])
print(f"slurm test: cluster install+start {t1 - t0:.1f} s, single-process study {r1 - r0:.2f} s, "
      f"Slurm array + analyze {s1 - s0:.1f} s, total {s1 - t0:.1f} s")
PY
if [ "$fail" = 0 ]; then
  echo "slurm test: 1 passed, 0 failed"
  rm -rf "$work"
else
  echo "slurm test: 0 passed, 1 failed"
  exit 1
fi
