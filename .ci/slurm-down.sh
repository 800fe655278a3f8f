#!/usr/bin/env bash
# CI: stops the Slurm and munge daemons that .ci/slurm-up.sh started (recorded in
# $STATE_DIR), slurmd first, and nothing else. Idempotent: without records it does
# nothing.
set -uo pipefail

STATE_DIR=/run/shatter-ci-slurm

log() { echo "slurm-down: $*"; }

stop() {
  local name=$1 record="$STATE_DIR/$1.pid" pid
  [ -s "$record" ] || return 0
  pid=$(cat "$record")
  # Only if that pid is still the daemon (not a reused pid).
  if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$name" ]; then
    log "stopping $name (pid $pid)"
    kill -TERM "$pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    if kill -0 "$pid" 2>/dev/null; then
      log "$name did not stop in 10 s: killing it"
      kill -KILL "$pid" 2>/dev/null
    fi
  fi
  rm -f "$record"
}

stop slurmd
stop slurmctld
stop munged
exit 0
