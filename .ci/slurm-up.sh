#!/usr/bin/env bash
# CI: a one-node Slurm cluster on this machine, for tests/slurm.rs.
#
# Installs Debian's slurm-wlm and munge, creates the munge key and the runtime
# directories, writes a one-node /etc/slurm/slurm.conf, starts munged (as the munge
# user), slurmctld and slurmd, and waits (bounded) until the node is idle. Daemons it
# starts are recorded in $STATE_DIR so that .ci/slurm-down.sh stops exactly those.
# Idempotent: a second run reuses the installation, the key and running daemons.
# Needs root; made for a fresh Debian 12 machine without systemd.
set -euo pipefail

STATE_DIR=/run/shatter-ci-slurm
CONF=/etc/slurm/slurm.conf
WAIT_S=${SLURM_UP_WAIT_S:-90}

log() { echo "slurm-up: $*"; }
die() { echo "slurm-up: error: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "must run as root"

# --- packages -------------------------------------------------------------------
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1 \
  || ! command -v sbatch >/dev/null 2>&1; then
  log "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  # No init system here: keep package scripts from trying to start services.
  policy_added=0
  if [ ! -e /usr/sbin/policy-rc.d ]; then
    printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
    chmod 0755 /usr/sbin/policy-rc.d
    policy_added=1
  fi
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
  if [ "$policy_added" -eq 1 ]; then rm -f /usr/sbin/policy-rc.d; fi
fi
command -v sbatch >/dev/null 2>&1 || die "sbatch not found after installing slurm-wlm"

# --- munge ------------------------------------------------------------------------
id munge >/dev/null 2>&1 || die "no munge user (the munge package creates it)"
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  log "creating /etc/munge/munge.key"
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 0400 /etc/munge/munge.key

# --- slurm directories and configuration ---------------------------------------
install -d -m 0755 "$STATE_DIR" /etc/slurm /run/slurm /var/log/slurm \
  /var/lib/slurm /var/lib/slurm/slurmctld /var/spool/slurmd

host=$(hostname -s)
# slurmd -C prints e.g. "NodeName=vm CPUs=2 Boards=1 ... RealMemory=7937".
hw=$(slurmd -C | sed -n 1p)
field() { printf '%s\n' "$hw" | tr ' ' '\n' | sed -n "s/^$1=//p"; }
cpus=$(field CPUs)
mem=$(field RealMemory)
[ -n "$cpus" ] && [ -n "$mem" ] || die "cannot read CPUs and RealMemory from 'slurmd -C': $hw"
# Leave a margin under the reported memory (never above it: the node would drain).
mem=$(( mem > 1024 ? mem - 256 : mem ))
node_hw=$(printf '%s\n' "$hw" | tr ' ' '\n' \
  | grep -E '^(CPUs|Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore)=' | tr '\n' ' ')

conf_new=$(mktemp)
cat >"$conf_new" <<EOF
# Written by shatter's .ci/slurm-up.sh: a one-node cluster for CI.
ClusterName=shatter-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
SlurmctldPidFile=/run/slurm/slurmctld.pid
SlurmdPidFile=/run/slurm/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SchedulerType=sched/backfill
MinJobAge=300
NodeName=$host ${node_hw}RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
if ! cmp -s "$conf_new" "$CONF"; then
  log "writing $CONF (NodeName=$host CPUs=$cpus RealMemory=$mem)"
  install -m 0644 "$conf_new" "$CONF"
  conf_changed=1
else
  conf_changed=0
fi
rm -f "$conf_new"

# --- daemons ----------------------------------------------------------------------
# alive PIDFILE: the pid in PIDFILE is a live process.
alive() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

if alive /run/munge/munged.pid; then
  log "munged already running"
else
  log "starting munged"
  runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
  cp /run/munge/munged.pid "$STATE_DIR/munged.pid"
fi
munge -n | unmunge >/dev/null || die "munge does not work (see /var/log/munge/munged.log)"

if alive /run/slurm/slurmctld.pid && alive /run/slurm/slurmd.pid && [ "$conf_changed" -eq 0 ]; then
  log "slurmctld and slurmd already running"
else
  if alive /run/slurm/slurmctld.pid || alive /run/slurm/slurmd.pid; then
    log "configuration changed: reconfiguring"
    scontrol reconfigure || true
  fi
  if ! alive /run/slurm/slurmctld.pid; then
    log "starting slurmctld"
    slurmctld
    for _ in $(seq 50); do alive /run/slurm/slurmctld.pid && break; sleep 0.2; done
    alive /run/slurm/slurmctld.pid || die "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
    cp /run/slurm/slurmctld.pid "$STATE_DIR/slurmctld.pid"
  fi
  if ! alive /run/slurm/slurmd.pid; then
    log "starting slurmd"
    slurmd
    for _ in $(seq 50); do alive /run/slurm/slurmd.pid && break; sleep 0.2; done
    alive /run/slurm/slurmd.pid || die "slurmd did not start (see /var/log/slurm/slurmd.log)"
    cp /run/slurm/slurmd.pid "$STATE_DIR/slurmd.pid"
  fi
fi

# --- wait for the node ----------------------------------------------------------
deadline=$(( $(date +%s) + WAIT_S ))
state=""
while :; do
  state=$(sinfo -h -N -n "$host" -o '%T' 2>/dev/null | head -n 1 || true)
  case "$state" in
    idle|mixed|allocated) break ;;
    down*|drain*|unknown*|"")
      # A node that came back after a restart may need a nudge.
      case "$state" in down*) scontrol update NodeName="$host" State=RESUME 2>/dev/null || true ;; esac ;;
  esac
  if [ "$(date +%s)" -ge "$deadline" ]; then
    sinfo -N -l >&2 || true
    tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
    die "node $host not idle after ${WAIT_S} s (state: ${state:-none})"
  fi
  sleep 1
done
log "node $host is $state"
sinfo
