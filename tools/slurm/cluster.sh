#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, for the tests (tools/slurm_test.sh) and for trying
# `hart sweep submit` by hand. Everything lives in STATE (configuration, sockets, logs, the
# accounting database), so nothing under /etc is changed and the daemons stop by process id.
#
#   tools/slurm/cluster.sh start STATE    # prints `export SLURM_CONF=...` to eval
#   tools/slurm/cluster.sh stop STATE
#
# Needs Debian's slurm-wlm, slurmdbd, munge and mariadb-server, and root (the daemons run as root:
# `SlurmUser=root`). `ProctrackType=proctrack/linuxproc` and `TaskPlugin=task/none` need no
# cgroups, which a container does not give.
set -euo pipefail

cmd=${1:?usage: cluster.sh start|stop STATE}
state=$(mkdir -p "${2:?usage: cluster.sh start|stop STATE}" && cd "$2" && pwd)
host=$(hostname -s)

stop() {
    # Newest first: the controller before the accounting daemon before munge and the database.
    for d in slurmd slurmctld slurmdbd munged mariadbd; do
        local pidf="$state/$d.pid"
        [ -f "$pidf" ] || continue
        local pid
        pid=$(cat "$pidf" 2>/dev/null || true)
        if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
            kill "$pid" 2>/dev/null || true
            for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
            kill -9 "$pid" 2>/dev/null || true
        fi
        rm -f "$pidf"
    done
}

wait_for() { # SECONDS WHAT COMMAND...
    local n=$1 what=$2
    shift 2
    for _ in $(seq $((n * 5))); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        sleep 0.2
    done
    echo "cluster.sh: $what did not come up; its log:" >&2
    tail -n 20 "$state/$what.log" >&2 || true
    return 1
}

start() {
    mkdir -p "$state/spool/ctld" "$state/spool/d" "$state/munge" "$state/db"
    chmod 700 "$state/munge"
    # munge: a private key and socket.
    if [ ! -f "$state/munge/munge.key" ]; then
        dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
        chmod 400 "$state/munge/munge.key"
    fi
    # The default socket: slurmctld's connection to slurmdbd ignores AuthInfo's socket.
    local sock=/run/munge/munge.socket.2
    mkdir -p /run/munge
    # A munged already serving that socket (the system's) serves the cluster as well.
    if ! munge --socket="$sock" -n >/dev/null 2>&1; then
        munged --force --key-file="$state/munge/munge.key" --socket="$sock" \
            --pid-file="$state/munged.pid" --log-file="$state/munged.log" --seed-file="$state/munge/seed"
        wait_for 10 munged munge --socket="$sock" -n
    fi

    # MariaDB for slurmdbd (sacct reads the accounting database), on a private socket, no TCP.
    local dbsock="$state/db/mysqld.sock"
    if [ ! -d "$state/db/data/mysql" ]; then
        mariadb-install-db --user=root --datadir="$state/db/data" --auth-root-authentication-method=normal \
            >"$state/mariadb-install.log" 2>&1
    fi
    # In a session of its own, as the other daemons are (they fork): a timeout of the caller's
    # process group does not stop it.
    setsid mariadbd --user=root --datadir="$state/db/data" --socket="$dbsock" --skip-networking \
        --pid-file="$state/mariadbd.pid" --log-error="$state/mariadbd.log" 2>>"$state/mariadbd.log" &
    wait_for 30 mariadbd mariadb --socket="$dbsock" -uroot -e 'select 1'

    local cpus
    cpus=$(nproc)
    cat >"$state/slurm.conf" <<CONF
ClusterName=hart
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
SlurmctldPort=${HART_SLURMCTLD_PORT:-6817}
SlurmdPort=${HART_SLURMD_PORT:-6818}
StateSaveLocation=$state/spool/ctld
SlurmdSpoolDir=$state/spool/d
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStoragePort=${HART_SLURMDBD_PORT:-6819}
JobCompType=jobcomp/none
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF="$state/slurm.conf"
    cat >"$state/slurmdbd.conf" <<CONF
AuthType=auth/munge
DbdHost=$host
DbdAddr=127.0.0.1
DbdPort=${HART_SLURMDBD_PORT:-6819}
SlurmUser=root
LogFile=$state/slurmdbd.log
PidFile=$state/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageLoc=slurm_acct_db
StorageUser=root
StoragePort=3306
CONF
    # slurmdbd reaches MariaDB through its socket when StorageHost is localhost.
    printf '[client]\nsocket=%s\n' "$dbsock" >"$state/my.cnf"
    chmod 600 "$state/slurmdbd.conf"
    # slurmdbd reads slurmdbd.conf beside $SLURM_CONF.
    MYSQL_UNIX_PORT="$dbsock" slurmdbd
    wait_for 30 slurmdbd bash -c "ss -ltn 2>/dev/null | grep -q ':${HART_SLURMDBD_PORT:-6819} ' || grep -q 'started' '$state/slurmdbd.log'"

    # The cluster must be known to the accounting database before the controller registers.
    sacctmgr -i add cluster hart >/dev/null 2>&1 || true
    slurmctld
    slurmd
    wait_for 30 slurmctld bash -c "sinfo -h -o %T | grep -qE '^(idle|mixed|allocated)'"
    echo "export SLURM_CONF=$SLURM_CONF"
}

case "$cmd" in
start) start ;;
stop) stop ;;
*) echo "usage: cluster.sh start|stop STATE" >&2; exit 2 ;;
esac
