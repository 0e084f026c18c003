#!/usr/bin/env bash
# One SLURM array task per source: task i makes the shard of line i+1 of SOURCES.txt
# (make_shard.sh). Submitted by slurm_submit.sh, which also queues the combining job after it.
#
#   sbatch --array=0-$((N-1)) slurm_shards.sbatch SOURCES.txt SHARD_DIR
#
#SBATCH --job-name=reef-shard
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
set -euo pipefail
list=$1
dir=$2
: "${SLURM_ARRAY_TASK_ID:?run me as a SLURM array task (sbatch --array=...)}"
src=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$list")
[ -n "$src" ] || { echo "slurm_shards: no line $((SLURM_ARRAY_TASK_ID + 1)) in $list" >&2; exit 1; }
exec "${REEF_SURVEY_DIR:?set by slurm_submit.sh}/make_shard.sh" "$src" "$dir"
