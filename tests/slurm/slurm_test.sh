#!/usr/bin/env bash
# A real single-node Slurm on this machine (Debian's slurm-wlm and munge,
# installed with apt if missing): starts munged, a controller and a node
# daemon with a configuration of their own in a temporary folder, submits
# the quick sweep as `powder sweep --emit slurm` writes it, waits for the
# array and the gathering job, and compares the dataset with a local sweep
# of the same file. Leaves no daemon running, whatever happens.
#
#   tests/slurm/slurm_test.sh [POWDER_BINARY]      (just slurm-test; run by .ci/run)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="$(realpath "${1:-${CARGO_TARGET_DIR:-target}/debug/powder}")"
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
        # Said, not hidden: a machine where Slurm cannot be installed skips
        # the test rather than failing CI for want of root.
        echo "slurm-test: SKIPPED: slurm-wlm and munge are not installed and this user cannot apt-get them"
        exit 0
    fi
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge) >/dev/null
fi
work="$(mktemp -d)"
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    pkill -f "slurmctld -D -f $work" 2>/dev/null || true
    pkill -f "slurmd -D -f $work" 2>/dev/null || true
    [ -f "$work/munged.pid" ] && kill "$(cat "$work/munged.pid")" 2>/dev/null || true
    sleep 1
    rm -rf "$work"
}
trap cleanup EXIT
host="$(hostname -s)"
mkdir -p "$work"/{state,spool,munge,log}
# munge: a key and a socket of our own.
dd if=/dev/urandom bs=1 count=1024 of="$work/munge/munge.key" 2>/dev/null
chmod 400 "$work/munge/munge.key"
chmod 700 "$work/munge"
munged --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
    --pid-file="$work/munged.pid" --log-file="$work/log/munged.log" --seed-file="$work/munge/seed" -f
export MUNGE_SOCKET="$work/munge/socket"
cpus="$(nproc)"
cat > "$work/slurm.conf" <<CONF
ClusterName=powdertest
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmUser=root
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -f "$work/slurm.conf" >"$work/log/slurmctld.out" 2>&1 & pids+=($!)
slurmd -D -f "$work/slurm.conf" >"$work/log/slurmd.out" 2>&1 & pids+=($!)
for _ in $(seq 60); do
    sinfo -h -o %T 2>/dev/null | grep -qE "idle|mixed" && break
    sleep 1
done
sinfo
# The sweep on Slurm, and locally.
"$bin" sweep pipelines/sweeps/quick.toml --out "$work/slurm-quick" --emit slurm --partition debug --cpus-per-task 1
bash "$work/slurm-quick/slurm/submit.sh"
for _ in $(seq 600); do
    [ -z "$(squeue -h 2>/dev/null)" ] && break
    sleep 1
done
if [ -n "$(squeue -h)" ]; then
    squeue
    echo "slurm-test: jobs still queued after 10 minutes" >&2
    exit 1
fi
cat "$work/slurm-quick/slurm/gather.log"
"$bin" sweep pipelines/sweeps/quick.toml --out "$work/local-quick" --progress plain 2>/dev/null
# Every file but the wall-clock ones: the timings tables, and points.parquet
# whose `seconds` column is wall time (its other columns are compared below).
hashes() {
    (cd "$1" && find . -name '*.parquet' ! -path '*timings*' ! -path '*/parts/*' ! -name points.parquet -exec sha256sum {} + | sort -k2)
}
venv="${POWDER_VENV:-$HOME/.cache/powder/venv}"
if [ -x "$venv/bin/python" ]; then
    "$venv/bin/python" - "$work/slurm-quick/points.parquet" "$work/local-quick/points.parquet" <<'PY'
import sys, pyarrow.parquet as pq
a, b = (pq.read_table(p).drop(["seconds"]) for p in sys.argv[1:])
assert a.equals(b), "points tables differ"
print("slurm-test: points.parquet equal but for seconds")
PY
fi
if diff <(hashes "$work/slurm-quick") <(hashes "$work/local-quick"); then
    echo "slurm-test: the Slurm dataset is byte-identical to the local one ($(hashes "$work/local-quick" | wc -l) files)"
else
    echo "slurm-test: the Slurm dataset differs from the local one" >&2
    exit 1
fi
