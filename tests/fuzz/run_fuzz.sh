#!/usr/bin/env bash
# Bounded fuzzing of every reader of outside input (tests/fuzz/fuzz_*.cpp).
#
# Usage: tests/fuzz/run_fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   (default 60 s, all targets)
#   JOBS=N   build parallelism (default 1)
#
# Configures build-fuzz with clang (libFuzzer + ASan + UBSan, no LibTorch, no GUI), builds the
# targets and runs each for SECONDS_PER_TARGET on a copy of its kept corpus tests/fuzz/corpus/<t>/.
# The copy lives in tests/fuzz/corpus-new/<t>/ (not committed): the inputs the fuzzer found
# interesting are added there; merge the good ones back by hand
# (build-fuzz/tests/fuzz/<t> -merge=1 tests/fuzz/corpus/<t> tests/fuzz/corpus-new/<t>).
# Crashes, leaks, timeouts and OOMs are written to tests/fuzz/findings/<t>/ (not committed);
# reproduce one with: build-fuzz/tests/fuzz/<t> tests/fuzz/findings/<t>/crash-...
# Prints per target the executions and the findings; exits 1 if anything was found.
set -uo pipefail
cd "$(dirname "$0")/../.."
SECONDS_PER_TARGET=${1:-60}
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  TARGETS=(fuzz_npy fuzz_json fuzz_weights fuzz_project fuzz_labels fuzz_pack fuzz_model_blob)
fi
BUILD_DIR=build-fuzz
JOBS=${JOBS:-1}

if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -G Ninja -S . -B "$BUILD_DIR" -DREEF_FUZZ=ON -DREEF_WITH_TORCH=OFF \
    -DREEF_BUILD_GUI=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo || exit 2
fi
cmake --build "$BUILD_DIR" -j"$JOBS" --target "${TARGETS[@]}" || exit 2

export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"

summary=()
found_any=0
for t in "${TARGETS[@]}"; do
  bin="$BUILD_DIR/tests/fuzz/$t"
  seeds="tests/fuzz/corpus/$t"
  work="tests/fuzz/corpus-new/$t"
  findings="tests/fuzz/findings/$t"
  log="$BUILD_DIR/fuzz-$t.log"
  rm -rf "$work"
  mkdir -p "$work" "$findings"
  cp -a "$seeds/." "$work/" 2>/dev/null || true
  before=$(find "$findings" -type f | wc -l)
  echo "== $t: ${SECONDS_PER_TARGET}s (log $log)"
  "$bin" "$work" -max_total_time="$SECONDS_PER_TARGET" -timeout=5 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$findings/" >"$log" 2>&1
  rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [ -n "$execs" ] || execs=$(grep -o '^#[0-9]*' "$log" | tail -1 | tr -d '#')
  after=$(find "$findings" -type f | wc -l)
  new=$((after - before))
  kept=$(find "$work" -type f | wc -l)
  if [ "$rc" -ne 0 ] || [ "$new" -ne 0 ]; then
    found_any=1
    grep -m3 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|ALARM|out-of-memory|deadly signal' "$log"
  fi
  summary+=("$(printf '%-14s executions %-10s findings %-3s (exit %s, corpus %s inputs)' "$t" "${execs:-?}" "$new" "$rc" "$kept")")
done

echo
echo "== fuzz summary (${SECONDS_PER_TARGET}s per target)"
printf '%s\n' "${summary[@]}"
exit $found_any
