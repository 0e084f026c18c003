#!/usr/bin/env bash
# The paper's two tables on the real data (../shared/data) and on the synthetic reef, for the classic
# backend and randomly initialised ResNet18 (and a project's model with MODEL=PROJECT.reef[:NAME]).
# Usage: tests/bench/eval/run_tables.sh BUILD_DIR [OUT_DIR]
# Writes OUT_DIR/*.txt (the tables) and *.time (/usr/bin/time -v: wall clock, peak RSS).
set -euo pipefail
BUILD=${1:?usage: run_tables.sh BUILD_DIR [OUT_DIR]}
OUT=${2:-/tmp/reef_eval_tables}
ROOT=$(cd "$(dirname "$0")/../../.." && pwd)
DATA=${REEF_SHARED_DATA:-$ROOT/../shared/data}
R=$BUILD/app/reefsearch
mkdir -p "$OUT"
run() {  # name, args...  (JSON=1 also writes OUT_DIR/name.json, a second run)
  local name=$1; shift
  /usr/bin/time -v "$R" "$@" > "$OUT/$name.txt" 2> "$OUT/$name.time"
  if [ "${JSON:-0}" = 1 ]; then "$R" "$@" --json > "$OUT/$name.json" 2>/dev/null; fi
  echo "== $name: $(grep 'Elapsed' "$OUT/$name.time" | awk '{print $NF}') wall, $(grep 'Maximum resident' "$OUT/$name.time" | awk '{print $NF}') KB peak"
  awk '/^model /{on=1} on&&/^$/{exit} on' "$OUT/$name.txt"
}
BACKENDS=(--backend classic,resnet18 --weights random)
if [ -n "${MODEL:-}" ]; then BACKENDS=(--model "$MODEL"); fi
if [ -d "$DATA/seathru_d3/patches/test" ]; then
  run seathru_classify eval classify --patches "$DATA/seathru_d3/patches/test" --shots 1,5,10 --repeats 10 "${BACKENDS[@]}"
fi
if [ -d "$DATA/suim" ]; then
  run suim_segment eval segment --images "$DATA/suim/images" --masks "$DATA/suim/masks" --palette suim \
    --shots 1,5,10 --repeats 5 "${BACKENDS[@]}"
fi
SYN=$OUT/synth
[ -d "$SYN/patches" ] || "$BUILD/tests/bench/eval/make_synth_eval" "$SYN" --frames 600 --step 20
run synth_classify eval classify --patches "$SYN/patches" --group-by '^[^/]+/(f[0-9]+)_' --shots 1,5,10 --repeats 10 "${BACKENDS[@]}"
run synth_segment eval segment --images "$SYN/seg/images" --masks "$SYN/seg/masks" --palette "$SYN/seg/classes.txt" \
  --shots 1,5,10 --repeats 3 "${BACKENDS[@]}"
