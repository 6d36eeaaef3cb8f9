#!/usr/bin/env bash
# A single-node Slurm "cluster" on this machine, with job accounting (sacct), for running a study
# through Slurm for real (tools/slurm/run_study.sh) without a cluster.
#
#   tools/slurm/single_node.sh          # install (apt), configure, start; waits until the node is idle
#   tools/slurm/single_node.sh start    # the same
#   tools/slurm/single_node.sh stop     # stop every daemon this script started (and only those)
#   tools/slurm/single_node.sh status   # which of its daemons run, and sinfo
#
# What it sets up (Debian 12: Slurm 22.05 from Debian's packages):
#   munged      authentication of every Slurm message (a local key, /etc/munge/munge.key)
#   mariadbd    the accounting database: sacct reads job records only through slurmdbd
#               (Slurm dropped the flat-file accounting store in 15.08), and slurmdbd's only
#               store is MySQL/MariaDB. Unix socket only (--skip-networking).
#   slurmdbd    the accounting daemon (slurm_acct_db in that MariaDB)
#   slurmctld   the controller, and slurmd the node daemon, of one node: this machine
#               (NodeName = `hostname -s`, CPUs/sockets/cores/RealMemory as `slurmd -C` reads
#               them), one partition `main`.
# This machine is a container without systemd (no init system at all), so the daemons are started
# directly, not through systemd units or init scripts, and Slurm's cgroup plugins are not used:
# a job's processes are tracked by their parent chain (ProctrackType=proctrack/linuxproc,
# TaskPlugin=task/none, JobAcctGatherType=jobacct_gather/linux), which needs no cgroup.conf and
# no cgroup hierarchy of Slurm's own.
# Every daemon listens only where it must: slurmctld, slurmd, slurmdbd on their ports (6817-6819),
# addressed as 127.0.0.1; MariaDB on its unix socket only.
#
# Idempotent: a daemon already running (its pid file names a live process) is left as it is;
# config files are rewritten only when their content changes (then a running slurmctld/slurmd is
# told with `scontrol reconfigure`). What it started is recorded in $STATE (one file per daemon),
# and `stop` stops those and only those.
#
# Environment: SLURM_CLUSTER_NAME (default yawdamp), SLURM_PARTITION (default main),
# YAWDAMP_SLURM_STATE (default /run/yawdamp-slurm), NO_INSTALL=1 (skip apt-get).
set -euo pipefail

MODE=${1:-start}
CLUSTER=${SLURM_CLUSTER_NAME:-yawdamp}
PARTITION=${SLURM_PARTITION:-main}
STATE=${YAWDAMP_SLURM_STATE:-/run/yawdamp-slurm}
HOST=$(hostname -s)
ETC=/etc/slurm
LOG=/var/log/slurm
SPOOL=/var/lib/slurm
DBSOCK=/run/mysqld/mysqld.sock
PACKAGES=(slurm-wlm slurmdbd munge mariadb-server)

say() { echo "single_node.sh: $*"; }

# The pid in pid file $1, when that process is alive and is the daemon $2 (its /proc comm): a
# daemon's pid file stays after it has stopped, and its pid may since belong to another process.
live_pid() {
  local f=$1 comm=$2 pid
  [ -s "$f" ] || return 1
  pid=$(tr -dc 0-9 <"$f")
  [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null && [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = "$comm" ] && echo "$pid"
}

# Wait (up to $2 s) until the command "$3..." succeeds.
wait_for() {
  local what=$1 secs=$2 i
  shift 2
  for ((i = 0; i < secs * 2; i++)); do
    if "$@" >/dev/null 2>&1; then return 0; fi
    sleep 0.5
  done
  say "timed out after ${secs} s waiting for $what" >&2
  return 1
}

# Write $1 with the content on stdin, mode $2, owner $3; returns 0 when the file changed.
write_if_changed() {
  local path=$1 mode=$2 owner=$3 tmp
  tmp=$(mktemp)
  cat >"$tmp"
  if [ -f "$path" ] && cmp -s "$tmp" "$path"; then
    rm -f "$tmp"
    return 1
  fi
  install -m "$mode" -o "${owner%:*}" -g "${owner#*:}" "$tmp" "$path"
  rm -f "$tmp"
  return 0
}

install_packages() {
  local missing=() p
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then return 0; fi
  [ "${NO_INSTALL:-0}" = 1 ] && { say "missing packages: ${missing[*]} (NO_INSTALL=1)" >&2; exit 1; }
  say "apt-get install ${missing[*]}"
  apt-get update -q
  # --no-install-recommends: the daemons and sacct need nothing more. Debian's postinst scripts
  # do not start the services here (policy-rc.d / no init system); this script starts them.
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
}

# Sets CHANGED=1 when slurm.conf or slurmdbd.conf changed.
configure() {
  local node_line cpus mem
  CHANGED=0
  install -d -m 0755 -o slurm -g slurm "$LOG" "$SPOOL" "$SPOOL/slurmctld" "$SPOOL/slurmd"
  install -d -m 0755 "$STATE" "$ETC"

  # The node as slurmd reads it (CPUs, Boards, SocketsPerBoard, CoresPerSocket, ThreadsPerCore,
  # RealMemory); RealMemory lowered by 5 % so that a little less free memory at a later start
  # does not drain the node (slurmd refuses a node with less memory than configured).
  node_line=$(slurmd -C | head -n 1)
  cpus=$(sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' <<<"$node_line")
  mem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node_line")
  mem=$((mem * 95 / 100))
  node_line=$(sed "s/RealMemory=[0-9]*/RealMemory=$mem/; s/^NodeName=[^ ]*/NodeName=$HOST/" <<<"$node_line")

  if write_if_changed "$ETC/slurm.conf" 0644 root:root <<EOF; then CHANGED=1; fi
# Written by tools/slurm/single_node.sh: a single-node cluster on $HOST.
ClusterName=$CLUSTER
SlurmctldHost=$HOST(127.0.0.1)
AuthType=auth/munge
SlurmUser=slurm
SlurmdUser=root
StateSaveLocation=$SPOOL/slurmctld
SlurmdSpoolDir=$SPOOL/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
# No cgroups in this container: processes tracked by parent pid, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
# CPUs and memory are the consumable resources; a job without --mem gets its CPUs' share.
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=$((mem / cpus))
# Accounting: job and step records through slurmdbd (what sacct reads).
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30
JobCompType=jobcomp/none
$node_line NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=$PARTITION Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF

  # slurmdbd.conf must be owned by SlurmUser and not readable by others (it holds the DB password).
  [ -s "$STATE/db_password" ] || (umask 077 && head -c 18 /dev/urandom | base64 | tr -dc A-Za-z0-9 >"$STATE/db_password")
  if write_if_changed "$ETC/slurmdbd.conf" 0600 slurm:slurm <<EOF; then CHANGED=1; fi
# Written by tools/slurm/single_node.sh.
AuthType=auth/munge
DbdHost=localhost
DbdAddr=127.0.0.1
SlurmUser=slurm
PidFile=$STATE/slurmdbd.pid
LogFile=$LOG/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageLoc=slurm_acct_db
StorageUser=slurm
StoragePass=$(cat "$STATE/db_password")
EOF
}

# Start "$name" with the command "$@" unless its pid file names a live process; record it as ours.
start_daemon() {
  local name=$1 pidfile=$2 secs=$3
  shift 3
  if live_pid "$pidfile" "$name" >/dev/null; then
    say "$name already running (pid $(live_pid "$pidfile" "$name"))"
    return 0
  fi
  say "starting $name"
  "$@"
  wait_for "$name's pid file $pidfile" "$secs" live_pid "$pidfile" "$name"
  cp "$pidfile" "$STATE/started.$name"
}

start_munge() {
  [ -s /etc/munge/munge.key ] || { mungekey --create --keyfile=/etc/munge/munge.key && chown munge:munge /etc/munge/munge.key && chmod 0400 /etc/munge/munge.key; }
  install -d -m 0755 -o munge -g munge /run/munge
  start_daemon munged /run/munge/munged.pid 20 runuser -u munge -- /usr/sbin/munged
  wait_for "munge" 20 bash -c 'munge -n | unmunge'
}

start_mariadb() {
  install -d -m 0755 -o mysql -g mysql /run/mysqld
  [ -d /var/lib/mysql/mysql ] || mariadb-install-db --user=mysql --datadir=/var/lib/mysql --skip-test-db >/dev/null
  if ! live_pid /run/mysqld/mysqld.pid mariadbd >/dev/null; then
    say "starting mariadbd"
    # mariadbd stays in the foreground: started in the background, its output to its log.
    setsid /usr/sbin/mariadbd --user=mysql --datadir=/var/lib/mysql --socket=$DBSOCK \
      --pid-file=/run/mysqld/mysqld.pid --skip-networking --log-error=/var/log/slurm/mariadb.log \
      </dev/null >/dev/null 2>&1 &
    wait_for "mariadbd" 60 mariadb-admin --socket=$DBSOCK ping
    cp /run/mysqld/mysqld.pid "$STATE/started.mariadbd"
  else
    say "mariadbd already running (pid $(live_pid /run/mysqld/mysqld.pid mariadbd))"
  fi
  # The accounting database's user (root reaches MariaDB through its unix socket, no password).
  mariadb --socket=$DBSOCK <<EOF
CREATE USER IF NOT EXISTS 'slurm'@'localhost';
ALTER USER 'slurm'@'localhost' IDENTIFIED BY '$(cat "$STATE/db_password")';
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
EOF
}

node_idle() {
  [ "$(sinfo -h -n "$HOST" -o %t 2>/dev/null)" = idle ]
}

start() {
  [ "$(id -u)" = 0 ] || { say "run as root" >&2; exit 1; }
  install_packages
  configure
  start_munge
  start_mariadb
  start_daemon slurmdbd "$STATE/slurmdbd.pid" 60 /usr/sbin/slurmdbd
  wait_for "slurmdbd" 60 sacctmgr -n show cluster
  # The cluster must be known to the accounting database before slurmctld registers with it.
  if ! sacctmgr -n -P show cluster format=cluster | grep -qx "$CLUSTER"; then
    sacctmgr -i add cluster "$CLUSTER"
  fi
  if [ "$CHANGED" = 1 ] && live_pid "$STATE/slurmctld.pid" slurmctld >/dev/null; then
    say "configuration changed: scontrol reconfigure"
    scontrol reconfigure
  fi
  start_daemon slurmctld "$STATE/slurmctld.pid" 60 /usr/sbin/slurmctld
  wait_for "slurmctld" 60 scontrol ping
  start_daemon slurmd "$STATE/slurmd.pid" 60 /usr/sbin/slurmd
  # A node that was down (e.g. slurmd stopped with jobs) comes back with ReturnToService=2; one
  # left drained by a failed start is resumed here.
  if sinfo -h -n "$HOST" -o %t | grep -qE 'drain|down'; then
    scontrol update nodename="$HOST" state=resume || true
  fi
  wait_for "node $HOST idle in sinfo" 120 node_idle
  say "ready: $(sinfo --version), cluster $CLUSTER"
  sinfo
}

# Stop one daemon that this script started: SIGTERM, then wait for it to go (SIGKILL after 30 s).
stop_daemon() {
  local name=$1 pid i
  [ -f "$STATE/started.$name" ] || return 0
  pid=$(live_pid "$STATE/started.$name" "$name" || true)
  if [ -n "$pid" ]; then
    say "stopping $name (pid $pid)"
    kill -TERM "$pid"
    for ((i = 0; i < 60; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.5; done
    if kill -0 "$pid" 2>/dev/null; then
      say "$name did not stop in 30 s: SIGKILL"
      kill -KILL "$pid"
    fi
  fi
  rm -f "$STATE/started.$name"
}

stop() {
  # The reverse order of start: the node, the controller, accounting, its database, munge.
  stop_daemon slurmd
  stop_daemon slurmctld
  stop_daemon slurmdbd
  stop_daemon mariadbd
  stop_daemon munged
}

status() {
  local name
  for name in munged mariadbd slurmdbd slurmctld slurmd; do
    if [ -f "$STATE/started.$name" ] && live_pid "$STATE/started.$name" "$name" >/dev/null; then
      echo "$name: running (pid $(live_pid "$STATE/started.$name" "$name"), started by this script)"
    else
      echo "$name: not running (as started by this script)"
    fi
  done
  sinfo 2>/dev/null || true
}

case "$MODE" in
  start) start ;;
  stop) stop ;;
  status) status ;;
  *) echo "usage: $0 [start|stop|status]" >&2; exit 2 ;;
esac
