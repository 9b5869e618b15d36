#!/usr/bin/env bash
# Installs splam's Debian 12 build and test dependencies, only those missing.
set -euo pipefail
packages=(cmake g++ make libceres-dev libeigen3-dev libsuitesparse-dev
          libgoogle-glog-dev libgflags-dev libgtest-dev libgmock-dev
          libbenchmark-dev librsvg2-bin
          clang clang-14 libclang-rt-14-dev)  # the fuzz smoke run (scripts/fuzz.sh)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all build and test dependencies are installed" >&2
fi
