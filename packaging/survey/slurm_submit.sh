#!/usr/bin/env bash
# The survey recipe on a SLURM cluster: one array task per source (slurm_shards.sbatch: track and
# embed into a shard), then, once every task has succeeded (afterok), one job that combines the
# shards, embeds what is missing and clusters (combine_shards.sh).
#
#   slurm_submit.sh OUT.reef SHARD_DIR SOURCES.txt [--wait] [SBATCH_OPTION...]
#
# SOURCES.txt: one video or image folder per line, paths the compute nodes can read; SHARD_DIR and
# OUT on storage they share. --wait blocks until the combining job ends (its exit status is this
# script's). SBATCH_OPTION (e.g. --partition=... --time=...) go to both sbatch calls. Prints the job
# ids. Environment: REEFSEARCH, TRACK_ARGS, EMBED_ARGS, CLUSTER_ARGS (passed on to the jobs).
set -euo pipefail
if [ $# -lt 3 ]; then sed -n '2,12p' "$0" >&2; exit 2; fi
out=$(realpath -m "$1")
dir=$(realpath -m "$2")
list=$(realpath "$3")
shift 3
wait=()
if [ "${1:-}" = "--wait" ]; then wait=(--wait); shift; fi
here=$(cd "$(dirname "$0")" && pwd)
n=$(grep -c . "$list")
[ "$n" -gt 0 ] || { echo "slurm_submit: $list lists no source" >&2; exit 1; }
mkdir -p "$dir"
export REEF_SURVEY_DIR="$here"
array=$(sbatch --parsable --export=ALL --array="0-$((n - 1))" --output="$dir/slurm-%A_%a.out" "$@" \
  "$here/slurm_shards.sbatch" "$list" "$dir")
shards=()
while IFS= read -r src; do
  [ -n "$src" ] || continue
  name=$(basename "$src")
  shards+=("$dir/${name%.*}.reef")
done < "$list"
echo "slurm_submit: array job $array ($n shards)"
final=$(sbatch --parsable --export=ALL --dependency="afterok:$array" --job-name=reef-combine \
  --output="$dir/slurm-combine-%j.out" "${wait[@]}" "$@" "$here/combine_shards.sh" "$out" "${shards[@]}")
echo "slurm_submit: combining job $final -> $out"
