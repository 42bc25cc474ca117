#!/usr/bin/env bash
# Single-node Slurm cluster on this machine, for the sharded-study test.
#   source tests/slurm/cluster.sh; slurm_install; slurm_start; ...; slurm_stop
# No systemd here: munged, slurmctld and slurmd are started by hand and stopped by their PIDs.
# Needs root and apt (Debian's slurmctld, slurmd, slurm-client, munge).

SLURM_STATE=${SLURM_STATE:-/var/spool/paquad-slurm}
SLURM_PIDS=()

slurm_can_run() {
  [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1
}

slurm_install() {
  local need=()
  for pkg in slurmctld slurmd slurm-client munge; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
  if [ "${#need[@]}" -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  fi
}

slurm_write_conf() {
  local host node
  host=$(hostname -s)
  # The node line as slurmd detects it (RealMemory must not exceed what it sees).
  node=$(slurmd -C | head -n 1)
  mkdir -p "$SLURM_STATE/ctld" "$SLURM_STATE/d" /etc/slurm
  cat > /etc/slurm/slurm.conf <<CONF
ClusterName=paquad
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MailProg=/bin/true
StateSaveLocation=$SLURM_STATE/ctld
SlurmdSpoolDir=$SLURM_STATE/d
SlurmctldPidFile=$SLURM_STATE/slurmctld.pid
SlurmdPidFile=$SLURM_STATE/slurmd.pid
SlurmctldLogFile=$SLURM_STATE/slurmctld.log
SlurmdLogFile=$SLURM_STATE/slurmd.log
ReturnToService=2
MaxArraySize=10000
${node} NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
}

slurm_start() {
  slurm_write_conf
  mkdir -p /run/munge && chown munge:munge /run/munge
  setpriv --reuid=munge --regid=munge --init-groups munged -F &
  SLURM_PIDS+=($!)
  local i
  for i in $(seq 1 50); do munge -n 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.2; done
  munge -n | unmunge >/dev/null || { echo "slurm: munge does not work" >&2; return 1; }
  slurmctld -D >"$SLURM_STATE/slurmctld.stdout" 2>&1 &
  SLURM_PIDS+=($!)
  slurmd -D >"$SLURM_STATE/slurmd.stdout" 2>&1 &
  SLURM_PIDS+=($!)
  for i in $(seq 1 100); do
    sinfo -h -o '%T' 2>/dev/null | grep -qx 'idle' && return 0
    sleep 0.3
  done
  echo "slurm: the node did not become idle" >&2
  sinfo >&2 || true
  tail -n 20 "$SLURM_STATE/slurmctld.log" "$SLURM_STATE/slurmd.log" >&2 || true
  return 1
}

slurm_stop() {
  local pid
  for pid in "${SLURM_PIDS[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${SLURM_PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
  SLURM_PIDS=()
}
