#!/usr/bin/env bash
# Sanitizer stage: the whole project (GUI and tests included, LibTorch off) built with
# AddressSanitizer + UndefinedBehaviorSanitizer in Debug, then every test except those labelled
# `embed` (they need LibTorch / Debian's python3-torchvision parity references, which a
# REEF_WITH_TORCH=OFF build does not have).
#
# Usage: tests/sanitize/run_sanitizers.sh [extra ctest args...]
#   BUILD_DIR (default build-asan), JOBS (default 2) can be set in the environment.
# Exit status: non-zero if the configure, the build or any test fails.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD_DIR=${BUILD_DIR:-build-asan}
JOBS=${JOBS:-2}
SAN_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"

GEN=()
if command -v ninja >/dev/null 2>&1; then GEN=(-G Ninja); fi
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
LAUNCHER=()
if command -v ccache >/dev/null 2>&1; then LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi

if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  cmake "${GEN[@]}" -S . -B "$BUILD_DIR" "${LAUNCHER[@]}" \
    -DCMAKE_BUILD_TYPE=Debug \
    -DREEF_WITH_TORCH=OFF \
    -DREEF_BUILD_GUI=ON \
    -DREEF_BUILD_TESTS=ON \
    -DCMAKE_CXX_FLAGS="$SAN_FLAGS" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined"
fi
cmake --build "$BUILD_DIR" -j"$JOBS"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
if [ -f tests/sanitize/lsan.supp ]; then
  export LSAN_OPTIONS="suppressions=$PWD/tests/sanitize/lsan.supp:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
fi
export QT_QPA_PLATFORM=offscreen

# -LE embed: the embed tests need LibTorch (off here); window, packaging and survey: the real-window
# test, the package check and the survey recipes (shell scripts and daemons around the same commands
# the other tests cover) run in stage 1.
cd "$BUILD_DIR"
ctest -LE "embed|window|packaging|survey" --output-on-failure -j"$JOBS" "$@"
