#!/usr/bin/env bash
# Tests deploy/slurm/cher-sweep on a real one-node Slurm cluster on loopback (DESIGN.md §9): a
# munge key and munged, a slurm.conf with the node at 127.0.0.1 and private ports, state and
# spool directories under a temp dir, slurmctld and slurmd; then a 2 seeds × {hrl, cher}
# point-maze sweep is submitted as a job array plus the dependent merge job, and checked.
# Run by hand, as root (it is not part of ctest): tests/coordinator/slurm_smoke.sh [BUILD_DIR]
# Needs the Debian packages slurm-wlm and munge. It runs in a private network namespace
# (unshare -n), so neither Slurm nor LCM traffic touches the host's network. The daemons are
# stopped by their pid files.
#
# With the runtime built (BUILD_DIR/bin/cher-learner), every point must finish: results.csv has
# 4 rows. Without it, only the Slurm wiring is checked: 4 array tasks and the merge job ran the
# coordinator (each point's log names its run), and results.csv exists with its header.
set -euo pipefail

# the whole cluster, and the runs' LCM traffic, live in a private network namespace
if [ "${CHER_SLURM_SMOKE_NETNS:-}" != 1 ]; then
  exec unshare -n env CHER_SLURM_SMOKE_NETNS=1 bash -c \
    'ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo &&
     ip addr add 10.254.0.1/32 dev lo &&
     exec "$0" "$@"' "$0" "$@"
fi
# (the extra address: Slurm binds through getaddrinfo(AI_ADDRCONFIG), which finds nothing to bind
# to when 127.0.0.1 is the only address)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build=$(realpath "${1:-$root/build}")
for cmd in munged slurmctld slurmd sbatch squeue; do
  command -v "$cmd" >/dev/null || { echo "slurm_smoke: $cmd missing: apt-get install slurm-wlm munge" >&2; exit 2; }
done
[ "$(id -u)" -eq 0 ] || { echo "slurm_smoke: run as root (the daemons are started here)" >&2; exit 2; }
[ -x "$build/bin/cher-coordinator" ] || { echo "slurm_smoke: $build/bin/cher-coordinator not built" >&2; exit 2; }

tmp=$(mktemp -d /tmp/cher-slurm-XXXXXX)
export SLURM_CONF=$tmp/slurm.conf
cleanup() {
  for pid_file in "$tmp/slurmd.pid" "$tmp/slurmctld.pid" "$tmp/munged.pid"; do
    [ -f "$pid_file" ] && kill "$(cat "$pid_file")" 2>/dev/null || true
  done
  sleep 1
  [ "${KEEP:-0}" = 1 ] && echo "slurm_smoke: kept $tmp" || rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

# munge on its own socket
mkdir -p "$tmp/munge" && chmod 700 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --force --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/munge.socket" \
  --pid-file="$tmp/munged.pid" --log-file="$tmp/munged.log" --seed-file="$tmp/munge/seed"

# one node on loopback, private ports
host=$(hostname -s)
base_port=$((17000 + RANDOM % 2000))
mkdir -p "$tmp/state" "$tmp/spool"
cat > "$SLURM_CONF" <<CONF
ClusterName=cher-smoke
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$base_port
SlurmdPort=$((base_port + 1))
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
JobCompType=jobcomp/none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=smoke Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 1 60); do
  timeout 5 sinfo -h -o '%T' 2>/dev/null | grep -qE '^idle' && break
  sleep 0.5
done
timeout 5 sinfo -h -o '%T' | grep -qE '^idle' || { echo "slurm_smoke: the node did not come up" >&2; cat "$tmp/slurmctld.log" "$tmp/slurmd.log" >&2; exit 1; }
echo "slurm_smoke: one-node cluster up ($host at 127.0.0.1, ports $base_port-$((base_port + 1)))"

# a small sweep: the smoke settings, 2 seeds × {hrl, cher}
cat > "$tmp/sweep.toml" <<SWEEP
[sweep]
envs = ["point-maze"]
algos = ["hrl", "cher"]
seeds = [0, 1]
[base.run]
steps = 3000
actors = 1
[base.exploration]
random_steps = 500
[base.algo]
learning_starts = 500
[base.eval]
every_steps = 1500
episodes = 2
SWEEP
CHER_COORDINATOR="$build/bin/cher-coordinator" CHER_SLURM_CPUS=1 \
  "$root/deploy/slurm/cher-sweep" "$tmp/sweep.toml" "$tmp/sweep" --time=30
for _ in $(seq 1 600); do
  [ -z "$(timeout 5 squeue -h 2>/dev/null)" ] && break
  sleep 1
done
[ -z "$(squeue -h)" ] || { echo "slurm_smoke: jobs still queued after 600 s" >&2; squeue >&2; exit 1; }

sweep=$tmp/sweep
tasks=$(ls "$sweep"/slurm/*_[0-9]*.out 2>/dev/null | grep -vc merge || true)
merged=$(ls "$sweep"/slurm/merge_*.out 2>/dev/null | wc -l)
point_logs=$(ls "$sweep"/logs/*.log 2>/dev/null | wc -l)
echo "slurm_smoke: $tasks array task outputs, $merged merge output, $point_logs point logs"
[ -f "$sweep/results.csv" ] || { echo "slurm_smoke: FAIL: no results.csv" >&2; cat "$sweep"/slurm/*.out >&2; exit 1; }
rows=$(($(wc -l < "$sweep/results.csv") - 1))
if [ -x "$build/bin/cher-learner" ]; then
  [ "$rows" -eq 4 ] || { echo "slurm_smoke: FAIL: results.csv has $rows rows, expected 4" >&2; cat "$sweep"/slurm/*.out >&2; exit 1; }
  echo "slurm_smoke: PASS: 4 runs finished through Slurm; $sweep/results.csv:"
  cat "$sweep/results.csv"
else
  [ "$tasks" -eq 4 ] && [ "$merged" -eq 1 ] && [ "$point_logs" -eq 4 ] ||
    { echo "slurm_smoke: FAIL: expected 4 task outputs, 1 merge output, 4 point logs" >&2; exit 1; }
  head -1 "$sweep/results.csv" | grep -q '^run_id,env,algo,seed' || { echo "slurm_smoke: FAIL: results.csv header" >&2; exit 1; }
  echo "slurm_smoke: PASS (wiring only: the runtime is not built, so each point stops at its config)"
  echo "slurm_smoke: one point's log:"; sed -n '1,3p' "$(ls "$sweep"/logs/*.log | head -1)"
fi
