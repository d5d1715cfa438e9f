#!/usr/bin/env bash
# A private single-node Slurm cluster for tests (issue 14): munged, slurmctld -D and slurmd -D
# started in the foreground under DIR, stopped by their PIDs. No systemd, no accounting
# (slurmdbd), proctrack/linuxproc and task/none (cgroups drain the node in containers),
# select/cons_tres, free ports, a long MinJobAge so that `scontrol show job` still knows
# finished jobs. Needs Debian's slurm-wlm and munge, and root (slurmd runs the jobs as root).
#   cluster.sh start DIR   prints the line to eval: export SLURM_CONF=DIR/slurm.conf
#                          (exit 77 when Slurm is not installed or does not come up)
#   cluster.sh stop DIR    stops the daemons it started (their PIDs in DIR/*.pid)
set -euo pipefail
cmd=${1:-} dir=${2:-}
[ -n "$cmd" ] && [ -n "$dir" ] || { echo "usage: cluster.sh start|stop DIR" >&2; exit 2; }

stop() {
    local p pid
    for p in slurmd slurmctld munged; do
        [ -f "$dir/$p.pid.own" ] || continue
        pid=$(cat "$dir/$p.pid.own")
        kill "$pid" 2>/dev/null || true
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
        rm -f "$dir/$p.pid.own"
    done
}
if [ "$cmd" = stop ]; then stop; exit 0; fi
[ "$cmd" = start ] || { echo "cluster.sh: unknown command $cmd" >&2; exit 2; }

for exe in munged slurmctld slurmd sbatch scontrol; do
    command -v "$exe" >/dev/null 2>&1 || [ -x "/usr/sbin/$exe" ] ||
        { echo "cluster.sh: $exe is not installed (apt-get install slurm-wlm munge)" >&2; exit 77; }
done
[ "$(id -u)" -eq 0 ] || { echo "cluster.sh: needs root (slurmd)" >&2; exit 77; }
PATH=$PATH:/usr/sbin
mkdir -p "$dir"/{munge,state,spool,log}
dir=$(cd "$dir" && pwd)
# munged refuses a socket under a folder others cannot traverse, and a key others can read.
chmod 755 "$dir" "$dir/munge"
d=$(dirname "$dir")
while [ "$d" != / ]; do
    case $(stat -c %A "$d" | cut -c10) in x|t) ;; *) false ;; esac ||
        { echo "cluster.sh: $d is not o+x: munged refuses a socket below it" >&2; exit 77; }
    d=$(dirname "$d")
done
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 600 "$dir/munge/munge.key"
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
ctldPort=$(free_port) slurmdPort=$(free_port)
cat >"$dir/slurm.conf" <<CONF
ClusterName=mgtest
SlurmctldHost=localhost
SlurmctldPort=$ctldPort
SlurmdPort=$slurmdPort
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
# Dependent jobs start within a second of their dependency (the defaults wait up to 60 s).
SchedulerParameters=sched_interval=1,bf_interval=1
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
MinJobAge=86400
KillWait=5
InactiveLimit=0
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
DependencyParameters=kill_invalid_depend
NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=mg Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$dir/slurm.conf
fail() { echo "cluster.sh: $*" >&2; tail -n 5 "$dir"/log/*.log >&2 2>/dev/null || true; stop; exit 77; }
munged -F --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" \
    --seed-file="$dir/munge/munge.seed" >/dev/null 2>&1 &
echo $! >"$dir/munged.pid.own"
for _ in $(seq 50); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$dir/munge/munge.socket" ] || fail "munged did not start"
slurmctld -D -f "$dir/slurm.conf" >"$dir/log/slurmctld.out" 2>&1 &
echo $! >"$dir/slurmctld.pid.own"
slurmd -D -N localhost -f "$dir/slurm.conf" >"$dir/log/slurmd.out" 2>&1 &
echo $! >"$dir/slurmd.pid.own"
for _ in $(seq 150); do
    state=$(sinfo -h -N -o %T 2>/dev/null | head -n 1 || true)
    case $state in idle*|mix*|alloc*) break ;; esac
    sleep 0.2
done
case ${state:-} in idle*|mix*|alloc*) ;; *) fail "the node did not come up (state '${state:-none}')" ;; esac
echo "export SLURM_CONF=$dir/slurm.conf"
