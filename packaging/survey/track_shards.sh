#!/usr/bin/env bash
# Tracks and embeds every video (or image folder) into a shard project of its own, in parallel with
# GNU parallel, then combines the shards into OUT.reef and clusters it: the survey recipe of
# docs/survey.md.
#
#   track_shards.sh OUT.reef SHARD_DIR SOURCE... [-- PARALLEL_OPTION...]
#
# Options after `--` go to GNU parallel: `-j 4` (jobs at once; default: one per core), or
# `--sshlogin 2/host1,2/host2 --transferfile {} --return {= s:.*/::; s:\.[^.]*$:: =}.reef --cleanup`
# to spread the shards over machines that have reefsearch installed (docs/survey.md).
# Environment: REEFSEARCH (the reefsearch program; default: the one on PATH), TRACK_ARGS and
# EMBED_ARGS (extra options for track and embed, e.g. TRACK_ARGS="--fps 5"), CLUSTER_ARGS.
# Each shard is make_shard.sh's: one that exists already is kept (a rerun after a failure only does
# what is missing); a failed shard stops the run (--halt now,fail=1) before anything is combined.
set -euo pipefail
if [ $# -lt 3 ]; then
  sed -n '2,16p' "$0" >&2
  exit 2
fi
out=$1
shards=$2
shift 2
sources=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do sources+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
command -v parallel > /dev/null || { echo "track_shards: GNU parallel is not installed (apt-get install parallel)" >&2; exit 1; }
reef=${REEFSEARCH:-reefsearch}
mkdir -p "$shards"
here=$(cd "$(dirname "$0")" && pwd)
export REEFSEARCH="$reef"
start=$(date +%s%N)
parallel --halt now,fail=1 "$@" "$here/make_shard.sh" {} "$shards" ::: "${sources[@]}"
tracked=$(date +%s%N)
list=()
for s in "${sources[@]}"; do n=$(basename "$s"); list+=("$shards/${n%.*}.reef"); done
"$here/combine_shards.sh" "$out" "${list[@]}"
done_at=$(date +%s%N)
ms() { echo "$(( ($1 - $2) / 1000000 ))"; }
echo "track_shards: ${#sources[@]} sources tracked and embedded in $(ms "$tracked" "$start") ms," \
  "combined and clustered in $(ms "$done_at" "$tracked") ms"
