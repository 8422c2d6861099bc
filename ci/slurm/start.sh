#!/usr/bin/env bash
# A real single-node Slurm cluster on localhost, for the sweep tests (`shoal sweep --slurm`):
# installs Debian's slurm-wlm and munge where they are missing, writes a minimal slurm.conf
# (slurmctld and slurmd on this host, every CPU in one partition "ci", no accounting, no
# cgroups), starts munged, slurmctld and slurmd, and waits until `sinfo` shows the node idle.
# Idempotent: daemons already answering are left running. Needs root (or sudo).
# State (spool, logs, pid files) lives under $SHOAL_SLURM_STATE (default /var/tmp/shoal-slurm).
set -euo pipefail

as_root=""
if [ "$(id -u)" -ne 0 ]; then as_root="sudo -E"; fi
state="${SHOAL_SLURM_STATE:-/var/tmp/shoal-slurm}"

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    $as_root apt-get update -qq
    $as_root apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

# munge: a key (the package makes one; make it if not), its run directory, the daemon.
if [ ! -s /etc/munge/munge.key ]; then
    $as_root mungekey --create --force
    $as_root chown munge:munge /etc/munge/munge.key
fi
$as_root mkdir -p /run/munge /var/log/munge /var/lib/munge
$as_root chown munge:munge /run/munge /var/log/munge /var/lib/munge
if ! munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1; then
    $as_root runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 50); do munge -n </dev/null 2>/dev/null | unmunge >/dev/null 2>&1 && break; sleep 0.1; done
fi

host="$(hostname -s)"
cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ {print int($2 / 1024 * 0.8)}' /proc/meminfo)"
$as_root mkdir -p "$state/ctld" "$state/d" /etc/slurm
$as_root tee /etc/slurm/slurm.conf >/dev/null <<CONF
# Written by ci/slurm/start.sh: one node, this host, for shoal's sweep tests.
ClusterName=shoal-ci
SlurmctldHost=${host}(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=${state}/ctld
SlurmdSpoolDir=${state}/d
SlurmctldPidFile=${state}/slurmctld.pid
SlurmdPidFile=${state}/slurmd.pid
SlurmctldLogFile=${state}/slurmctld.log
SlurmdLogFile=${state}/slurmd.log
SlurmctldPort=6817
SlurmdPort=6818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
# Schedule array tasks as soon as a slot frees (the defaults delay batch scheduling by up to
# 3 s: 2.2–2.7 s of overhead per task here instead of 0.9 s; BENCHMARKS.md).
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0,default_queue_depth=1000
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MaxArraySize=1001
MinJobAge=3600
KillWait=10
SlurmdTimeout=60
NodeName=${host} NodeAddr=127.0.0.1 CPUs=${cpus} RealMemory=${mem_mb} State=UNKNOWN
PartitionName=ci Nodes=${host} Default=YES MaxTime=INFINITE State=UP
CONF

if ! scontrol ping 2>/dev/null | grep -q "is UP"; then
    $as_root /usr/sbin/slurmctld
else
    $as_root scontrol reconfigure
fi
if ! pgrep -x slurmd >/dev/null; then
    $as_root /usr/sbin/slurmd
fi

# Wait (at most 60 s) for the node to take work.
for _ in $(seq 120); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -qx idle; then
        sinfo
        exit 0
    fi
    sleep 0.5
done
echo "ci/slurm/start.sh: the node did not become idle within 60 s" >&2
sinfo -N -l >&2 || true
tail -n 20 "$state/slurmctld.log" "$state/slurmd.log" >&2 || true
exit 1
