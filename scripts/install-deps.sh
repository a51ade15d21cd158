#!/usr/bin/env bash
# Installs every build and run dependency from Debian packages (needs root or sudo).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
PKGS="cmake ninja-build g++ libsundials-dev libeigen3-dev libhdf5-dev libyaml-cpp-dev libgtest-dev \
python3-numpy python3-h5py python3-matplotlib python3-scipy python3-yaml"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "installing:$missing"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing
else
  echo "all dependencies present"
fi
