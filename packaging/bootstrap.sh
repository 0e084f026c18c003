#!/usr/bin/env bash
# The two set-up commands of the README:
#   bash packaging/bootstrap.sh demo   install dependencies, build, open the GUI on the demo project
#   bash packaging/bootstrap.sh test   install dependencies, build, run the whole test suite
# Run as root (or a user with sudo) on Debian 12. Re-running is cheap: apt skips what is installed,
# ninja and ccache rebuild only what changed.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
mode="${1:-}"
shift || true
case "$mode" in
  demo|test) ;;
  *) echo "usage: bash packaging/bootstrap.sh demo|test" >&2; exit 2 ;;
esac

if [ "$mode" = test ]; then
  bash packaging/install-deps.sh --with-tests
else
  bash packaging/install-deps.sh
fi

build="${REEF_BUILD_DIR:-$here/build}"
jobs="${REEF_JOBS:-$(nproc)}"
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
# Paths relative to the checkout in ccache's keys: a fresh clone elsewhere reuses the cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$here}" CCACHE_NOHASHDIR="${CCACHE_NOHASHDIR:-1}"
cmake -G Ninja -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build "$build" -j "$jobs"

if [ "$mode" = demo ]; then
  if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ] && [ -z "${QT_QPA_PLATFORM:-}" ]; then
    echo "bootstrap: no display found (DISPLAY is empty). The build is done; on a desktop run:" >&2
    echo "  $build/app/reefsearch-studio --demo" >&2
    echo "or build the demo without a GUI: $build/app/reefsearch demo ~/reefsearch-demo" >&2
    exit 1
  fi
  exec "$build/app/reefsearch-studio" --demo "$@"
fi

cd "$build"
ctest --output-on-failure -j 2 --timeout 900
