#!/usr/bin/env bash
# Bring up a one-node SLURM cluster on this machine (Debian's slurm-wlm + munge), idempotently.
#   .ci/slurm-up.sh      install if needed, configure, start munged/slurmctld/slurmd, wait until `srun true` works
#   .ci/slurm-down.sh    stop the daemons this script started
# Needs root and apt-get; exits 3 (and says why) without them, so callers can skip with a reason.
# No systemd (PID 1 is not init here) and cgroups v1: proctrack/linuxproc, task/none, no cgroup plugins;
# the daemons are started directly and daemonise.  No accounting daemon: the workflow profile asks the
# SLURM executor plugin to poll job status with squeue, and MinJobAge keeps finished jobs visible to it.
set -euo pipefail

STATE=/var/lib/hotspots-slurm
CONF_DIR=/etc/slurm
log() { echo "[slurm-up] $*" >&2; }

if [ "$(id -u)" != 0 ]; then log "not root: cannot install or start SLURM"; exit 3; fi
if ! command -v apt-get >/dev/null; then log "no apt-get: cannot install SLURM"; exit 3; fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
   || ! command -v srun >/dev/null; then
  log "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; } \
    || { log "apt-get install slurm-wlm munge failed"; exit 3; }
fi

# munge: a key, then the daemon as the munge user
mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
chmod 0700 /etc/munge /var/lib/munge /var/log/munge
chmod 0400 /etc/munge/munge.key
chmod 0755 /run/munge
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
  log "starting munged"
  runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 50); do munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi

# slurm.conf: the node line from `slurmd -C`
HOST=$(hostname -s)
mkdir -p "$CONF_DIR" "$STATE/ctld" "$STATE/d" /var/log/slurm /run/slurm
chown -R slurm:slurm "$STATE/ctld" /var/log/slurm 2>/dev/null || true
NODE=$(slurmd -C | head -1 | sed 's/ UpTime=.*//')
# keep some memory for the controller and the system; RealMemory in MB
CONF=$(cat <<EOF
# written by hotspots .ci/slurm-up.sh
ClusterName=hotspots
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=300
KillWait=5
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
$NODE State=UNKNOWN
PartitionName=main Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
)
if [ ! -f "$CONF_DIR/slurm.conf" ] || [ "$(cat "$CONF_DIR/slurm.conf")" != "$CONF" ]; then
  printf '%s\n' "$CONF" > "$CONF_DIR/slurm.conf"
  # a changed configuration: restart what runs
  for d in slurmd slurmctld; do
    if [ -f /run/slurm/$d.pid ] && kill -0 "$(cat /run/slurm/$d.pid)" 2>/dev/null; then
      kill "$(cat /run/slurm/$d.pid)"; sleep 1
    fi
  done
fi

running() { [ -f "/run/slurm/$1.pid" ] && kill -0 "$(cat "/run/slurm/$1.pid")" 2>/dev/null; }
if ! running slurmctld; then log "starting slurmctld"; /usr/sbin/slurmctld; fi
if ! running slurmd; then log "starting slurmd"; /usr/sbin/slurmd; fi

# sinfo can show the node idle before slurmd registered: wait on a real job step
for i in $(seq 60); do
  if timeout 10 srun -N1 -n1 -t 1 true 2>/dev/null; then log "cluster up (node $HOST)"; exit 0; fi
  if [ "$i" = 5 ]; then scontrol update nodename="$HOST" state=resume 2>/dev/null || true; fi
  sleep 1
done
log "srun true did not succeed within 60 s; see /var/log/slurm/"
exit 1
