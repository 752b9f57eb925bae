#!/usr/bin/env bash
# Installs exactly the Debian 12 packages the project builds, tests and runs with.
# Idempotent: packages already present are skipped by apt-get.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git xz-utils
  clang libclang-rt-14-dev clang-format clang-tidy
  libtorch-dev libopenblas0-pthread
  libzmq3-dev cppzmq-dev libmsgpack-cxx-dev
  libgpiod-dev libtomlplusplus-dev
  liburdfdom-dev liborocos-kdl-dev libeigen3-dev
  libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libpng-dev libsystemd-dev
  liblo-tools can-utils
  python3-zmq python3-msgpack python3-numpy
  libgif-dev
  liblo-dev
  nlohmann-json3-dev
  libboost-dev
  libgloo-dev
  chromium  # the viewer page's browser test (tests/viewer_web: headless, WebGL on SwiftShader)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# node + npm run the Foxglove client test (tests/foxglove, `npm ci`). Debian's nodejs/npm only
# when no node/npm is on the PATH: a NodeSource node ships its own npm, and Debian's npm
# package would conflict with it.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  for p in nodejs npm; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
fi

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
