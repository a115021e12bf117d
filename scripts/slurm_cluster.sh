#!/usr/bin/env bash
# A one-node Slurm cluster on localhost, for testing `washboard sweep --emit
# slurm` against the real thing. Sourced by scripts/slurm_test.sh.
#
#   slurm_up STATE_DIR    install (Debian's slurm-wlm and munge, if missing),
#                         write a private munge key and slurm.conf under
#                         STATE_DIR, start munged, slurmctld and slurmd, and
#                         export SLURM_CONF so sbatch/squeue/sacct use them
#   slurm_down            stop the three daemons this shell started
#
# Nothing outside STATE_DIR is configured: no /etc/slurm, no system munge
# key. Meant for a container where we are root: no cgroups (proctrack
# linuxproc), SlurmUser root, one node named localhost.

slurm_install() {
    if command -v slurmctld >/dev/null && command -v munged >/dev/null; then
        return 0
    fi
    echo "== installing slurm-wlm and munge (apt)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
}

slurm_up() {
    local state=$1
    slurm_install
    mkdir -p "$state"/{munge,spool,ctld,log}
    chmod 700 "$state/munge"
    SLURM_STATE=$(cd "$state" && pwd)
    local cpus
    cpus=$(nproc)
    dd if=/dev/urandom of="$SLURM_STATE/munge/munge.key" bs=1024 count=1 status=none
    chmod 400 "$SLURM_STATE/munge/munge.key"
    munged --force \
        --socket="$SLURM_STATE/munge/munge.socket" \
        --key-file="$SLURM_STATE/munge/munge.key" \
        --pid-file="$SLURM_STATE/munge/munged.pid" \
        --seed-file="$SLURM_STATE/munge/munged.seed" \
        --log-file="$SLURM_STATE/log/munged.log"
    cat >"$SLURM_STATE/slurm.conf" <<EOF
ClusterName=washboard-test
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SLURM_STATE/munge/munge.socket
SlurmctldPort=26817
SlurmdPort=26818
StateSaveLocation=$SLURM_STATE/ctld
SlurmdSpoolDir=$SLURM_STATE/spool
SlurmctldPidFile=$SLURM_STATE/slurmctld.pid
SlurmdPidFile=$SLURM_STATE/slurmd.pid
SlurmctldLogFile=$SLURM_STATE/log/slurmctld.log
SlurmdLogFile=$SLURM_STATE/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$SLURM_STATE/log/jobcomp.txt
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
NodeName=localhost CPUs=$cpus State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF="$SLURM_STATE/slurm.conf"
    slurmctld -f "$SLURM_CONF"
    slurmd -f "$SLURM_CONF" -N localhost
    # The node registers within a few seconds.
    local i
    for i in $(seq 1 60); do
        if sinfo -h -N -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
            return 0
        fi
        sleep 1
    done
    echo "slurm: the node did not come up; logs in $SLURM_STATE/log" >&2
    sinfo -N -l >&2 || true
    tail -n 20 "$SLURM_STATE/log/slurmctld.log" "$SLURM_STATE/log/slurmd.log" >&2 || true
    return 1
}

slurm_down() {
    local f pid
    [ -n "${SLURM_STATE:-}" ] || return 0
    for f in slurmd.pid slurmctld.pid munge/munged.pid; do
        if [ -f "$SLURM_STATE/$f" ]; then
            pid=$(cat "$SLURM_STATE/$f")
            kill "$pid" 2>/dev/null || true
            # Wait for it to go, so the next start finds its ports free.
            for _ in $(seq 1 50); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
        fi
    done
}
