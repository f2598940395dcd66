#!/usr/bin/env bash
# `ahead eval` as a Slurm array job: one shard per array task, then a merge job.
#
#   sbatch [SBATCH OPTIONS] tools/cluster/eval.sbatch --out DIR [EVAL OPTIONS...]
#
# Submit from the repository (the folder with build/bin/ahead) or set AHEAD_BIN. Every
# option after the script goes to `ahead eval` (--episodes, --sample, --seed, --agents,
# --backend, --jobs, --config, --set, ...); --out DIR is the final report's folder.
# Array task I of N runs `ahead eval --shard I/N --out DIR/shard-I --resume`; the first
# task submits the merge job (`--dependency=afterok` on the whole array), which runs
# `ahead eval-merge DIR/shard-* --out DIR`: DIR then holds results.jsonl, summary.json,
# table.md, ... as one `ahead eval` with the same options writes them (docs/cluster.md).
# Resumable: rerun the same sbatch command after lost tasks; the complete shards skip in
# seconds (--resume), the others run, and the merge follows. docs/cluster.md.
#
# The defaults below are sbatch options; override them on the sbatch command line:
#   --array=0-3          N shards = the array's size (its ids must be contiguous)
#   --cpus-per-task=2    episodes run in parallel per task (--jobs; defaults to this)
#   --time=02:00:00      per task; an offline eval runs about 4 episodes x agent per CPU-minute
#   --output=...         each task's log (default slurm-<array job>_<task>.out in the submit folder)
#SBATCH --job-name=ahead-eval
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  echo "eval.sbatch: submit it with sbatch (an array job): sbatch tools/cluster/eval.sbatch --out DIR [EVAL OPTIONS]" >&2
  exit 2
fi
ahead=${AHEAD_BIN:-${SLURM_SUBMIT_DIR:-.}/build/bin/ahead}
out="" args=() jobs_given=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --out) out=${2:-}; shift 2 ;;
    --out=*) out=${1#--out=}; shift ;;
    --shard|--shard=*|--resume) echo "eval.sbatch: $1 is set per array task" >&2; exit 2 ;;
    --jobs|--jobs=*) jobs_given=1; args+=("$1"); shift ;;
    *) args+=("$1"); shift ;;
  esac
done
[[ $jobs_given -eq 1 ]] || args+=(--jobs "${SLURM_CPUS_PER_TASK:-1}")
[[ -n "$out" ]] || { echo "eval.sbatch: --out DIR is required (the merged report's folder)" >&2; exit 2; }
[[ -x "$ahead" ]] || { echo "eval.sbatch: no ahead binary at $ahead (set AHEAD_BIN)" >&2; exit 2; }
count=${SLURM_ARRAY_TASK_COUNT:?eval.sbatch: Slurm did not set SLURM_ARRAY_TASK_COUNT}
first=${SLURM_ARRAY_TASK_MIN:-0} last=${SLURM_ARRAY_TASK_MAX:-$((count - 1))}
if [[ $((last - first + 1)) -ne $count ]]; then
  echo "eval.sbatch: the array's ids must be contiguous (e.g. --array=0-3), got $count tasks from $first to $last;" \
    "to finish a run that lost tasks, resubmit the whole array (complete shards are skipped)" >&2
  exit 2
fi
index=$((SLURM_ARRAY_TASK_ID - first))
mkdir -p "$out"
if [[ $index -eq 0 && ${SLURM_RESTART_COUNT:-0} -eq 0 ]]; then  # once, also when Slurm requeues the task
  # The merge waits for every task of this array; if one fails it is cancelled
  # (--kill-on-invalid-dep) and the rerun submits a new one. In the job's own partition,
  # account and QOS. A script, not --wrap: --wrap runs /bin/sh, and %q is bash's quoting.
  shards=()
  for ((i = 0; i < count; ++i)); do shards+=("$out/shard-$i"); done
  printf '#!/usr/bin/env bash\nexec %s\n' "$(printf '%q ' "$ahead" eval-merge "${shards[@]}" --out "$out")" \
    >"$out/merge.sh"
  where=()
  [[ -n "${SLURM_JOB_PARTITION:-}" ]] && where+=(--partition="$SLURM_JOB_PARTITION")
  [[ -n "${SLURM_JOB_ACCOUNT:-}" ]] && where+=(--account="$SLURM_JOB_ACCOUNT")
  [[ -n "${SLURM_JOB_QOS:-}" ]] && where+=(--qos="$SLURM_JOB_QOS")
  if sbatch --parsable --job-name=ahead-eval-merge --dependency="afterok:$SLURM_ARRAY_JOB_ID" \
    --kill-on-invalid-dep=yes "${where[@]}" --output="$out/merge-%j.out" \
    --time="${AHEAD_MERGE_TIME:-00:20:00}" --cpus-per-task=1 "$out/merge.sh" >"$out/merge.jobid"; then
    echo "eval.sbatch: merge job $(cat "$out/merge.jobid") after array job $SLURM_ARRAY_JOB_ID"
  else  # the shards still run; the merge can be run by hand afterwards
    echo "eval.sbatch: could not submit the merge job; after the array, run: bash $out/merge.sh" >&2
  fi
fi
echo "eval.sbatch: shard $index/$count on $(hostname) -> $out/shard-$index"
exec "$ahead" eval "${args[@]}" --shard "$index/$count" --out "$out/shard-$index" --resume
