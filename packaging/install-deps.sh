#!/usr/bin/env bash
# Installs everything ReefSearch needs to build, test and run on Debian 12 (as root, or with sudo).
# Idempotent: packages already present are skipped by apt. Nothing else is downloaded.
set -euo pipefail

BUILD_DEPS=(
  build-essential cmake ninja-build ccache pkg-config
  qtbase5-dev libopencv-dev libeigen3-dev libsqlite3-dev libtorch-dev libssl-dev libzip-dev
  nlohmann-json3-dev libcli11-dev
  libgtest-dev googletest
  libopenblas0-pthread
)
# Test references and headless GUI checks (only for the test command and benchmarks).
TEST_DEPS=(
  python3 python3-numpy python3-scipy python3-sklearn python3-torchvision python3-fastcluster python3-opencv
  xvfb xauth sqlite3 time openbox xdotool imagemagick
  parallel slurm-wlm munge
)

want=("${BUILD_DEPS[@]}")
if [ "${1:-}" = "--with-tests" ]; then want+=("${TEST_DEPS[@]}"); fi

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#want[@]} packages already installed"
  exit 0
fi
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
