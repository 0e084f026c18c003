#!/usr/bin/env bash
# One shard of a survey: a project of its own for one video or image folder, tracked and embedded.
#
#   make_shard.sh SOURCE SHARD_DIR      -> SHARD_DIR/<source name without extension>.reef
#
# Written under a temporary name and renamed when complete, so a shard that exists is whole and a
# rerun keeps it. Used by track_shards.sh (GNU parallel) and slurm_shards.sbatch (a SLURM array).
# Environment: REEFSEARCH (default: reefsearch on PATH), TRACK_ARGS, EMBED_ARGS.
set -euo pipefail
if [ $# -ne 2 ]; then sed -n '2,9p' "$0" >&2; exit 2; fi
src=$1
dir=$2
reef=${REEFSEARCH:-reefsearch}
name=$(basename "$src")
name=${name%.*}
final="$dir/$name.reef"
tmp="$dir/.$name.partial.reef"
if [ -e "$final" ]; then echo "$final: kept"; exit 0; fi
mkdir -p "$dir"
rm -f "$tmp" "$tmp-wal" "$tmp-shm"
"$reef" new "$tmp" > /dev/null
# shellcheck disable=SC2086
"$reef" track "$tmp" "$src" ${TRACK_ARGS:-} > /dev/null
# shellcheck disable=SC2086
"$reef" embed "$tmp" ${EMBED_ARGS:-} > /dev/null
mv "$tmp" "$final"
echo "$final: done"
