#!/usr/bin/env bash
# A real single-node Slurm on this machine, for `make test-slurm`: installs Debian's slurm-wlm
# and munge, writes a minimal slurm.conf for localhost from `slurmd -C`, starts munged,
# slurmctld and slurmd directly (no systemd), and waits until the node is idle.
# Idempotent: a running cluster is left as it is. Needs root (or sudo).
set -euo pipefail
if [ "$(id -u)" = 0 ]; then as_root=(); else as_root=(sudo); fi

if command -v sinfo >/dev/null && sinfo -h -o %T 2>/dev/null | grep -qxE 'idle|mixed|allocated'; then
    echo "slurm: already up"; sinfo; exit 0
fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    "${as_root[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq --no-install-recommends \
        slurm-wlm munge >/dev/null
fi

conf=/etc/slurm/slurm.conf
host=$(hostname -s)
# `slurmd -C` prints this node's NodeName line (CPUs, sockets, cores, memory) and an UpTime line.
node=$(slurmd -C | grep '^NodeName=')
"${as_root[@]}" mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm /run/munge
"${as_root[@]}" tee "$conf" >/dev/null <<CONF
# Minimal single-node Slurm for transfer-bench's tests (scripts/slurm-up.sh).
ClusterName=tb
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
# No accounting database; finished jobs go to a text file that \`sacct -c\` reads.
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=/var/log/slurm/jobcomp.log
# Requeued jobs may start again at once (the tests requeue on SIGTERM).
MinJobAge=30
KillWait=30
$node State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

if [ ! -s /etc/munge/munge.key ]; then
    "${as_root[@]}" mkdir -p /etc/munge
    "${as_root[@]}" dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
"${as_root[@]}" chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge 2>/dev/null || true
"${as_root[@]}" chmod 0400 /etc/munge/munge.key
if ! pgrep -x munged >/dev/null; then
    "${as_root[@]}" runuser -u munge -- /usr/sbin/munged
fi
pgrep -x slurmctld >/dev/null || "${as_root[@]}" /usr/sbin/slurmctld
pgrep -x slurmd >/dev/null || "${as_root[@]}" /usr/sbin/slurmd

for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -qx idle; then
        echo "slurm: node $host idle"; sinfo; exit 0
    fi
    sleep 1
done
echo "slurm: the node did not become idle; logs:" >&2
tail -n 20 /var/log/slurm/slurmctld.log /var/log/slurm/slurmd.log >&2 || true
sinfo >&2 || true
exit 1
