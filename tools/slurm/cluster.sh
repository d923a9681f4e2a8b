#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for testing the README's array job for real:
#   tools/slurm/cluster.sh start   install slurm-wlm and munge with apt where missing, write a munge key
#                                  and a minimal slurm.conf (this node, its real CPU count), start munged,
#                                  slurmctld and slurmd, and wait until `sinfo` shows the node idle
#   tools/slurm/cluster.sh stop    cancel every job and stop the three daemons
# Needs root (SlurmUser=root, as a one-machine test cluster may run; proctrack/linuxproc and task/none
# need no cgroups). State, logs and pid files go under $UWBSIM_SLURM_DIR (default /tmp/uwbsim-slurm).
# Exits 0 when the node is idle (start) or everything is stopped (stop); otherwise prints why, one line
# prefixed "slurm: cannot start:", and exits 3.
set -euo pipefail

DIR=${UWBSIM_SLURM_DIR:-/tmp/uwbsim-slurm}
CONF=/etc/slurm/slurm.conf
cannot() { printf 'slurm: cannot start: %s\n' "$*" >&2; exit 3; }

stop() {
    command -v scancel >/dev/null && scancel --quiet --full --user root 2>/dev/null || true
    for pid in "$DIR/slurmd.pid" "$DIR/slurmctld.pid" "$DIR/munged.pid"; do
        [[ -f $pid ]] && kill "$(cat "$pid")" 2>/dev/null || true
    done
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
    pkill -x munged 2>/dev/null || true
    sleep 1
    rm -f "$DIR"/*.pid
}

start() {
    [[ $(id -u) == 0 ]] || cannot "needs root (the test cluster runs its daemons as root)"
    if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null; then
        command -v apt-get >/dev/null || cannot "slurm-wlm and munge are not installed and there is no apt-get"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >"$DIR.apt.log" 2>&1 ||
            { apt-get update -q >>"$DIR.apt.log" 2>&1 &&
              DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm munge >>"$DIR.apt.log" 2>&1; } ||
            cannot "apt-get install slurm-wlm munge failed (log: $DIR.apt.log)"
    fi
    stop
    mkdir -p "$DIR/ctld" "$DIR/d" /etc/slurm /etc/munge /run/munge /var/lib/munge /var/log/munge
    # munge: a key readable by munge only, the daemon as the munge user.
    if [[ ! -s /etc/munge/munge.key ]]; then
        dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    fi
    chown -R munge:munge /etc/munge /run/munge /var/lib/munge /var/log/munge
    chmod 0700 /etc/munge /var/lib/munge /var/log/munge
    chmod 0755 /run/munge
    chmod 0400 /etc/munge/munge.key
    if ! munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
        runuser -u munge -- /usr/sbin/munged --pid-file="$DIR/munged.pid" ||
            cannot "munged did not start"
    fi
    munge -n | unmunge >/dev/null 2>&1 || cannot "munge cannot encode and decode a credential"

    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(awk '/MemTotal/ { printf "%d", $2 / 1024 * 0.9 }' /proc/meminfo)
    cat >"$CONF" <<CONF
# Written by tools/slurm/cluster.sh: a one-node test cluster.
ClusterName=uwbsim-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
KillWait=10
StateSaveLocation=$DIR/ctld
SlurmdSpoolDir=$DIR/d
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/slurmctld.log
SlurmdLogFile=$DIR/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    slurmctld -i || cannot "slurmctld did not start (log: $DIR/slurmctld.log)"
    slurmd || cannot "slurmd did not start (log: $DIR/slurmd.log)"
    for _ in $(seq 1 60); do
        if [[ $(sinfo -h -n "$host" -o %t 2>/dev/null) == idle ]]; then
            printf 'slurm: node %s idle (%s CPUs, %s MB)\n' "$host" "$cpus" "$mem"
            return 0
        fi
        sleep 0.5
    done
    cannot "the node is not idle after 30 s: $(sinfo -h -o '%n %t %E' 2>&1 | head -n 1) (logs: $DIR)"
}

case ${1:-} in
    start) mkdir -p "$DIR"; start ;;
    stop) stop; printf 'slurm: stopped\n' ;;
    *) printf 'usage: %s start|stop\n' "$0" >&2; exit 2 ;;
esac
