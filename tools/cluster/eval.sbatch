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
index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
mkdir -p "$out"
if [[ $index -eq 0 ]]; then
  # The merge waits for every task of this array; it never runs if one fails (rerun).
  shards=()
  for ((i = 0; i < count; ++i)); do shards+=("$out/shard-$i"); done
  merge=$(printf '%q ' "$ahead" eval-merge "${shards[@]}" --out "$out")
  sbatch --parsable --job-name=ahead-eval-merge --dependency="afterok:$SLURM_ARRAY_JOB_ID" \
    --output="$out/merge-%j.out" --time="${AHEAD_MERGE_TIME:-00:20:00}" --cpus-per-task=1 \
    --wrap="$merge" >"$out/merge.jobid"
  echo "eval.sbatch: merge job $(cat "$out/merge.jobid") after array job $SLURM_ARRAY_JOB_ID"
fi
echo "eval.sbatch: shard $index/$count on $(hostname) -> $out/shard-$index"
exec "$ahead" eval "${args[@]}" --shard "$index/$count" --out "$out/shard-$index" --resume
