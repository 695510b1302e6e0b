#!/bin/sh
# A single-node SLURM cluster on this machine (slurmctld + slurmd + munged on 127.0.0.1), for
# tests/cluster (make test-cluster) and for trying romexp's submitit_slurm launcher (docs/cluster.md).
#   sudo apt-get install slurm-wlm munge          # Debian/Ubuntu: slurmctld, slurmd, munge
#   tests/cluster/slurm_local.sh start [DIR]      # prints: export SLURM_CONF=DIR/slurm.conf
#   tests/cluster/slurm_local.sh stop  [DIR]
# Everything (config, munge key and socket, spool, state, logs, pid files) lives in DIR (default
# /tmp/romexp-slurm), so the machine's own /etc/slurm and munge are untouched. Runs as the current
# user (SlurmUser = SlurmdUser = that user; as root it is root). No cgroups: proctrack/linuxproc,
# task/none. Ports: ROMEXP_SLURMCTLD_PORT (default 6917) and that + 1 for slurmd.
set -eu
cmd=${1:-start}
D=${2:-/tmp/romexp-slurm}
PORT=${ROMEXP_SLURMCTLD_PORT:-6917}
CPUS=${ROMEXP_SLURM_CPUS:-$(nproc)}
MEM=${ROMEXP_SLURM_MEM_MB:-4000}
USER_NAME=$(id -un)
SBIN=${ROMEXP_SLURM_SBIN:-/usr/sbin}

stop() {
  for p in slurmd slurmctld munged; do
    if [ -f "$D/$p.pid" ]; then
      pid=$(cat "$D/$p.pid")
      kill "$pid" 2>/dev/null || true
      i=0; while kill -0 "$pid" 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
      rm -f "$D/$p.pid"
    fi
  done
}

if [ "$cmd" = stop ]; then stop; exit 0; fi
[ "$cmd" = start ] || { echo "usage: $0 start|stop [DIR]" >&2; exit 2; }
for exe in "$SBIN/munged" "$SBIN/slurmctld" "$SBIN/slurmd"; do
  [ -x "$exe" ] || { echo "$exe not found: apt-get install slurm-wlm munge" >&2; exit 3; }
done
stop
mkdir -p "$D/spool" "$D/state" "$D/munge" "$D/log"
chmod 700 "$D/munge"
[ -f "$D/munge/munge.key" ] || { dd if=/dev/urandom bs=1 count=1024 of="$D/munge/munge.key" 2>/dev/null; chmod 400 "$D/munge/munge.key"; }
"$SBIN/munged" --force --socket="$D/munge/munge.socket" --key-file="$D/munge/munge.key" \
  --pid-file="$D/munged.pid" --log-file="$D/log/munged.log" --seed-file="$D/munge/munge.seed"
cat > "$D/slurm.conf" <<CONF
ClusterName=romexp-local
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=$USER_NAME
SlurmdUser=$USER_NAME
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$D/munge/munge.socket
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmctldPidFile=$D/slurmctld.pid
SlurmdPidFile=$D/slurmd.pid
SlurmdSpoolDir=$D/spool
StateSaveLocation=$D/state
SlurmctldLogFile=$D/log/slurmctld.log
SlurmdLogFile=$D/log/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=30
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
CONF
export SLURM_CONF="$D/slurm.conf"
"$SBIN/slurmctld" -i
"$SBIN/slurmd" -N localhost
i=0
until sinfo -h -o %t 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; do
  i=$((i + 1))
  if [ $i -gt 100 ]; then
    echo "slurm did not come up; logs in $D/log" >&2
    tail -n 20 "$D/log/slurmctld.log" "$D/log/slurmd.log" >&2 || true
    exit 4
  fi
  sleep 0.2
done
echo "export SLURM_CONF=$D/slurm.conf"
