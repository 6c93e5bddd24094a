#!/usr/bin/env bash
# A single-node Slurm cluster on localhost for the test suite, kept entirely under its scratch
# folder so that it never touches a real cluster on the same machine: its own slurm.conf (clients
# find it through SLURM_CONF), state, spool, logs, munge key and munge socket, and `down` stops only
# the daemons that `up` started, by the pids it recorded.
#   .ci/slurm.sh up     install (apt) if needed, write the config, start munged, slurmctld, slurmd
#   .ci/slurm.sh down   stop those daemons
#   .ci/slurm.sh conf   print the config path (export SLURM_CONF="$(.ci/slurm.sh conf)")
set -euo pipefail
scratch=${TIA_SLURM_SCRATCH:-/tmp/tia-slurm}
conf=$scratch/slurm.conf
munge_dir=$scratch/munge
socket=$munge_dir/munge.socket

stop_pid_file() {  # kill the process a pid file of ours names, if it still runs, and wait for it
  local file=$1 pid
  [ -f "$file" ] || return 0
  pid=$(cat "$file")
  if [ -n "$pid" ] && kill "$pid" 2>/dev/null; then
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  fi
  rm -f "$file"
}

down() {
  stop_pid_file "$scratch/slurmd.pid"
  stop_pid_file "$scratch/slurmctld.pid"
  stop_pid_file "$munge_dir/munged.pid"
}

up() {
  if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq slurmctld slurmd slurm-client munge >/dev/null
  fi
  down
  host=$(hostname -s)
  memory=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) - 1024 ))
  mkdir -p "$scratch"/{state,spool,log} "$munge_dir"
  [ -s "$munge_dir/munge.key" ] || dd if=/dev/urandom of="$munge_dir/munge.key" bs=1 count=1024 status=none
  chown -R munge:munge "$munge_dir"
  chmod 700 "$munge_dir"
  chmod 400 "$munge_dir/munge.key"
  runuser -u munge -- /usr/sbin/munged --force --socket="$socket" --key-file="$munge_dir/munge.key" \
    --pid-file="$munge_dir/munged.pid" --log-file="$munge_dir/munged.log" --seed-file="$munge_dir/munged.seed"
  cat > "$conf" <<CONF
ClusterName=tia-ci
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldLogFile=$scratch/log/slurmctld.log
SlurmdLogFile=$scratch/log/slurmd.log
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldPort=16817
SlurmdPort=16818
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
JobAcctGatherType=jobacct_gather/none
ReturnToService=2
MinJobAge=300
NodeName=$host CPUs=$(nproc) RealMemory=$memory State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$conf
  slurmctld -f "$conf"
  slurmd -f "$conf"
  for _ in $(seq 60); do
    if sinfo -h -o %T 2>/dev/null | grep -q idle; then
      echo "slurm up on $host (SLURM_CONF=$conf)"
      return 0
    fi
    sleep 1
  done
  echo "slurm did not come up; logs in $scratch/log" >&2
  return 1
}

case "${1:-up}" in
  up) up ;;
  down) down ;;
  conf) echo "$conf" ;;
  *) echo "usage: $0 up|down|conf" >&2; exit 2 ;;
esac
