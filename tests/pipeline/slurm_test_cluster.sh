#!/bin/bash
# Starts and stops a one-node Slurm cluster for the pipeline's batch tests: munged, slurmctld and
# slurmd from Debian 12's munge and slurm-wlm packages, configured and running entirely inside
# one folder (a munge key, socket and logs; slurm.conf with its state, spool and logs). Needs
# root (slurmd runs jobs as their user).
#
#   slurm_test_cluster.sh start DIR   # prints "export SLURM_CONF=DIR/slurm.conf" on success
#   slurm_test_cluster.sh stop DIR
#
# Exit status of start: 0 when the node answers and is idle; 77 (the "skip" status) when the
# cluster cannot start here (not root, packages missing, daemons refuse to run), with one line
# on stderr saying why. Ports: MVCAP_SLURM_PORT (slurmctld, default 6917) and the next one
# (slurmd).
set -u
cmd=${1:-}
dir=${2:-}
if [[ -z "$cmd" || -z "$dir" ]]; then
  echo "usage: $0 start|stop DIR" >&2
  exit 2
fi
skip() {
  echo "slurm test cluster: cannot start: $*" >&2
  exit 77
}

stop_cluster() {
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [[ -s "$pidfile" ]] || continue
    pid=$(cat "$pidfile")
    kill "$pid" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
    rm -f "$pidfile"
  done
}

if [[ "$cmd" == stop ]]; then
  stop_cluster
  exit 0
fi
[[ "$cmd" == start ]] || { echo "usage: $0 start|stop DIR" >&2; exit 2; }

[[ $(id -u) -eq 0 ]] || skip "not root"
for program in munged mungekey slurmctld slurmd sbatch squeue scontrol; do
  command -v "$program" >/dev/null 2>&1 || [[ -x /usr/sbin/$program ]] ||
    skip "$program not installed (apt-get install slurm-wlm munge)"
done
export PATH=$PATH:/usr/sbin

mkdir -p "$dir"/munge "$dir"/state "$dir"/spool || skip "cannot create $dir"
dir=$(cd "$dir" && pwd)
chmod 700 "$dir/munge"
port=${MVCAP_SLURM_PORT:-6917}
host=$(hostname -s)
cpus=$(nproc)
memory_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)

[[ -s "$dir/munge/munge.key" ]] || mungekey --create --keyfile="$dir/munge/munge.key" >/dev/null 2>&1 ||
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
munged --force --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed" >/dev/null 2>&1 || skip "munged did not start (see $dir/munge/munged.log)"

cat > "$dir/slurm.conf" <<CONF
ClusterName=mvcaptest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
MinJobAge=3600
MaxArraySize=10001
KillWait=5
NodeName=$host CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$dir/slurm.conf"
slurmctld -c -f "$SLURM_CONF" >>"$dir/slurmctld.log" 2>&1 || { stop_cluster; skip "slurmctld did not start (see $dir/slurmctld.log)"; }
slurmd -c -f "$SLURM_CONF" >>"$dir/slurmd.log" 2>&1 || { stop_cluster; skip "slurmd did not start (see $dir/slurmd.log)"; }
for _ in $(seq 100); do
  state=$(sinfo -h -N -o "%t" 2>/dev/null | head -1)
  if [[ "$state" == idle* || "$state" == mix* || "$state" == alloc* ]]; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.2
done
stop_cluster
skip "the node did not become idle within 20 s (state '${state:-none}'; see $dir/slurmd.log)"
