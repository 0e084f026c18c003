#!/usr/bin/env bash
# The end of a survey run: the shards combined into OUT.reef (reefsearch combine: nothing is
# re-embedded), whatever is not embedded yet embedded, and OUT over-clustered for the workbench.
#
#   combine_shards.sh OUT.reef SHARD.reef...
#
# Environment: REEFSEARCH (default: reefsearch on PATH), EMBED_ARGS, CLUSTER_ARGS.
set -euo pipefail
if [ $# -lt 2 ]; then sed -n '2,7p' "$0" >&2; exit 2; fi
reef=${REEFSEARCH:-reefsearch}
out=$1
shift
"$reef" combine "$out" "$@"
# shellcheck disable=SC2086
"$reef" embed "$out" ${EMBED_ARGS:-} > /dev/null
# shellcheck disable=SC2086
"$reef" cluster "$out" ${CLUSTER_ARGS:-} > /dev/null
"$reef" info "$out"
