#!/usr/bin/env bash
# ctest ParallelEval (label cluster): tools/cluster/eval-parallel on this machine (GNU
# parallel, sshlogin ':'): 3 shards merged equal one `ahead eval` with the same options
# (but for the host-timing figures, same_results.py); after one shard's folder is deleted, a rerun runs only that shard.
# Exit 77 (ctest: skipped) where GNU parallel is missing (tools/test installs it).
# Usage: parallel_eval.sh AHEAD_BINARY REPOSITORY
set -euo pipefail
ahead=$(realpath "$1") repo=$(realpath "$2")
command -v parallel >/dev/null || { echo "skipped: GNU parallel is not installed (Debian: parallel)"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
eval_args=(--episodes builtin --seed 7 --agents ahead,anticipatory --no-pictures)
"$ahead" eval "${eval_args[@]}" --jobs 2 --out "$work/single" >/dev/null
"$repo/tools/cluster/eval-parallel" --shards 3 --jobs-per-host 2 --ahead "$ahead" -- "${eval_args[@]}" \
  --out "$work/par" >"$work/first.out"
python3 "$repo/tests/cluster/same_results.py" "$work/single" "$work/par" || { echo "FAIL: the results differ from the single-process eval"; exit 1; }
rm -rf "$work/par/shard-1" "$work/par/results.jsonl" "$work/par/summary.json"
"$repo/tools/cluster/eval-parallel" --shards 3 --jobs-per-host 2 --ahead "$ahead" -- "${eval_args[@]}" \
  --out "$work/par" >"$work/rerun.out"
skipped=$(grep -c "already holds this run's" "$work/rerun.out" || true)
[[ $skipped -eq 2 ]] || { echo "FAIL: expected shards 0 and 2 skipped, $skipped were"; cat "$work/rerun.out"; exit 1; }
grep -q "^shard 1.*already holds" "$work/rerun.out" && { echo "FAIL: shard 1 was skipped"; exit 1; }
python3 "$repo/tests/cluster/same_results.py" "$work/single" "$work/par" || { echo "FAIL: the results differ after the rerun"; exit 1; }
echo "ok: 3 shards over GNU parallel identical to one process (but host timing); the rerun ran only shard 1"
