#!/bin/sh
# Ward benchmark (see bench_ward.py). usage: tests/bench/cluster/bench_ward.sh BUILD_DIR [bench_ward.py options]
#   e.g. tests/bench/cluster/bench_ward.sh build-cluster --sizes 5000,10000,20000 [--with-100k]
set -e
build=${1:?usage: bench_ward.sh BUILD_DIR [options]}
shift
exe="$build/tests/bench/cluster/bench_ward"
[ -x "$exe" ] || { echo "bench_ward.sh: $exe not built (ninja -C $build bench_ward)" >&2; exit 1; }
exec /usr/bin/python3 "$(dirname "$0")/bench_ward.py" --exe "$exe" "$@"
