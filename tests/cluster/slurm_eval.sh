#!/usr/bin/env bash
# ctest SlurmEval (label cluster): tools/cluster/eval.sbatch on a real single-node Slurm.
# Installs Debian's slurm-wlm and munge where missing, starts munged, slurmctld and slurmd
# for this machine with a generated slurm.conf (its own ports and spool folders), submits
# the built-in scenarios as a 4-task array, waits for the merge job and checks that
# results.jsonl and summary.json equal one `ahead eval`'s with the same options but for
# the host-timing figures (same_results.py); then deletes one shard's folder, resubmits, and checks that only that shard
# ran again and the merge is still identical. Exit 77 (ctest: skipped) with the reason
# where Slurm cannot be installed or started (not root, no apt, daemons refuse).
# Usage: slurm_eval.sh AHEAD_BINARY REPOSITORY
set -euo pipefail
ahead=$(realpath "$1") repo=$(realpath "$2")
skip() { echo "skipped: $*"; exit 77; }
[[ "$(id -u)" -eq 0 ]] || skip "starting Slurm's daemons needs root"
need=()
for pkg in slurm-wlm munge; do
  [[ "$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null)" == installed ]] || need+=("$pkg")
done
if [[ ${#need[@]} -gt 0 ]]; then
  echo "installing ${need[*]}"
  { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${need[@]}"; } \
    >/tmp/ahead-slurm-apt.log 2>&1 || skip "apt-get install ${need[*]} failed (see /tmp/ahead-slurm-apt.log)"
fi

work=$(mktemp -d /tmp/ahead-slurm.XXXXXX)
pids=() munge_pid=""
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  [[ -n "$munge_pid" ]] && kill "$munge_pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

# munge: the key the package made (or one made here), a daemon unless one runs already.
if [[ ! -s /etc/munge/munge.key ]]; then
  mkdir -p /etc/munge
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
  chown munge:munge /etc/munge/munge.key 2>/dev/null || true
  chmod 0400 /etc/munge/munge.key
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /run/munge /var/log/munge /var/lib/munge 2>/dev/null || true
if ! munge -n >/dev/null 2>&1; then
  runuser -u munge -- munged >"$work/munged.out" 2>&1 || munged --force >>"$work/munged.out" 2>&1 ||
    skip "munged did not start: $(tail -1 "$work/munged.out")"
  for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
  munge -n >/dev/null 2>&1 || skip "munge does not answer"
  munge_pid=$(cat /run/munge/munged.pid 2>/dev/null || true)  # ours: stopped at the end
fi

host=$(hostname -s)
cpus=$(nproc)
memory_mb=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2))
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<CONF
ClusterName=ahead-test
SlurmctldHost=$host
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
KillWait=5
NodeName=$host CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
ready=0
for _ in $(seq 60); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed)'; then ready=1; break; fi
  sleep 1
done
[[ $ready -eq 1 ]] || skip "the Slurm node did not come up: $(tail -2 "$work/slurmctld.log" "$work/slurmd.log" 2>/dev/null | tr '\n' ' ')"
echo "slurm: node $host up ($cpus CPUs)"

eval_args=(--episodes builtin --seed 5 --agents ahead,reactive,anticipatory --no-pictures)
t0=$(date +%s.%N)
"$ahead" eval "${eval_args[@]}" --jobs 1 --out "$work/single" >/dev/null
t1=$(date +%s.%N)

# Submits the array and waits for it and the merge job; prints the array's wall seconds
# (diagnostics go to stderr: this runs inside $(...)).
submit_and_wait() {
  rm -f "$work/slurm/merge.jobid"
  local start array merge="" active=""
  start=$(date +%s.%N)
  array=$(cd "$work" && AHEAD_BIN="$ahead" sbatch --parsable --array=0-3 --cpus-per-task=1 \
    --output="$work/task-%a.out" "$repo/tools/cluster/eval.sbatch" "${eval_args[@]}" --out "$work/slurm") || {
    echo "FAIL: sbatch refused the array" >&2
    return 1
  }
  for _ in $(seq 600); do
    [[ -s "$work/slurm/merge.jobid" ]] && merge=$(cat "$work/slurm/merge.jobid")
    # Jobs still pending, running or completing (finished ones may stay listed a while).
    active=$(squeue -h -t PD,R,CG,CF -j "${array%%;*}${merge:+,$merge}" 2>/dev/null || true)
    [[ -n "$merge" && -z "$active" ]] && break
    sleep 1
  done
  if [[ -z "$merge" || -n "$active" ]]; then
    { echo "FAIL: the jobs did not finish in 600 s"; squeue; cat "$work"/task-*.out; } >&2
    return 1
  fi
  awk -v a="$(date +%s.%N)" -v b="$start" 'BEGIN { printf "%.1f", a - b }'
}
array_s=$(submit_and_wait) || exit 1
python3 "$repo/tests/cluster/same_results.py" "$work/single" "$work/slurm" || { echo "FAIL: the results differ from the single-process eval"; exit 1; }
echo "slurm: 4-task array + merge identical to one process (but host timing); wall: array $array_s s, single process $(awk -v a="$t1" -v b="$t0" 'BEGIN { printf "%.1f", a - b }') s"

# A lost task: its folder gone. The rerun runs only that shard.
rm -rf "$work/slurm/shard-2" "$work/slurm/results.jsonl" "$work/slurm/summary.json" "$work"/task-*.out
rerun_s=$(submit_and_wait) || exit 1
for i in 0 1 3; do
  grep -q "already holds this run's" "$work/task-$i.out" || { echo "FAIL: shard $i ran again"; cat "$work/task-$i.out"; exit 1; }
done
if grep -q "already holds this run's" "$work/task-2.out"; then echo "FAIL: shard 2 was skipped"; exit 1; fi
python3 "$repo/tests/cluster/same_results.py" "$work/single" "$work/slurm" || { echo "FAIL: the results differ after the rerun"; exit 1; }
echo "ok: the rerun ran only shard 2 ($rerun_s s) and merged identical again"
