#!/usr/bin/env bash
# A single-node Slurm on this machine, for the test that submits `vibrobed sweep
# --slurm`'s script to a real scheduler: Debian 12's slurmctld, slurmd,
# slurm-client and munge (22.05), configured for this host alone and started
# directly (no systemd). Everything stays on localhost.
# Idempotent: when the scheduler already answers, it only says so.
set -euo pipefail
pin="22.05.8-4+deb12u3"
munge_pin="0.5.15-2+deb12u1"

if command -v sinfo >/dev/null 2>&1 && timeout 10 sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
  echo "Slurm:    $(sinfo -V) on $(hostname -s) (running)"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "a single-node Slurm needs root to install and start: run 'sudo $0'" >&2
  exit 1
fi
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "Slurm:    installing Debian packages slurmctld slurmd slurm-client ($pin) and munge ($munge_pin)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "slurmctld=$pin" "slurmd=$pin" "slurm-client=$pin" \
    "munge=$munge_pin" >/dev/null
fi
found=$(dpkg-query -W -f='${Version}' slurmctld)
if [ "$found" != "$pin" ]; then
  echo "Slurm:    slurmctld is version $found; the test is pinned to $pin" >&2
  exit 1
fi

host=$(hostname -s)
cpus=$(nproc)
mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge
cat > /etc/slurm/slurm.conf <<EOF
# Written by vibrobed's scripts/install-slurm.sh: one node, this host.
ClusterName=vibrobed
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
KillWait=30
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

# munge: its key must be the munge user's alone.
[ -s /etc/munge/munge.key ] || mungekey --create --keyfile=/etc/munge/munge.key
chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
chmod 0700 /etc/munge && chmod 0400 /etc/munge/munge.key
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged
pgrep -x slurmctld >/dev/null || /usr/sbin/slurmctld
pgrep -x slurmd >/dev/null || /usr/sbin/slurmd
for _ in $(seq 60); do
  if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "Slurm:    $(sinfo -V) on $host, $cpus CPUs (started)"
    exit 0
  fi
  sleep 1
done
echo "Slurm did not come up; see /var/log/slurm/slurmctld.log and slurmd.log:" >&2
tail -n 5 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
exit 1
