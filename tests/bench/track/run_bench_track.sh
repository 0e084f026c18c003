#!/bin/sh
# Builds and runs the tracking benchmark and the defaults measurements on the real footage.
# usage: tests/bench/track/run_bench_track.sh [build-dir]   (default: build)
set -e
root=$(cd "$(dirname "$0")/../../.." && pwd)
build=${1:-$root/build}
ninja -C "$build" -j1 bench_track measure_track
export REEF_SHARED_DATA=${REEF_SHARED_DATA:-$root/../shared/data}
"$build/tests/bench/track/bench_track" --repeats 3
if [ -n "$REEF_MEASURE" ]; then "$build/tests/bench/track/measure_track"; fi
