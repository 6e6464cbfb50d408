#!/usr/bin/env bash
# Stop the one-node SLURM cluster of .ci/slurm-up.sh (slurmd, slurmctld, munged), by their pid files.
# Idempotent: stopping a cluster that is not running does nothing.
set -uo pipefail
for pidfile in /run/slurm/slurmd.pid /run/slurm/slurmctld.pid /run/munge/munged.pid; do
  if [ -f "$pidfile" ]; then
    pid=$(cat "$pidfile")
    if kill -0 "$pid" 2>/dev/null; then
      kill "$pid"
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    fi
    rm -f "$pidfile"
  fi
done
echo "[slurm-down] stopped" >&2
