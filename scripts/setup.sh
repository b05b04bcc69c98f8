#!/usr/bin/env bash
# Installs, idempotently, the Debian packages ccge needs (Debian 12, as root or via sudo).
#   bash scripts/setup.sh           what building and running `ccge` (and its plots) needs (the
#                                   test and benchmark libraries too: CMake configures them)
#   bash scripts/setup.sh --tests   that, and what every test needs: the Cortex-M toolchain and
#                                   QEMU, clang with libFuzzer, Slurm and munge, stress-ng
# Packages already present are not fetched again; apt-get update runs only when something
# is missing. Nothing is downloaded from anywhere but Debian's archive.
set -euo pipefail

run_packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libode-dev libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev
  libbenchmark-dev
  python3 python3-matplotlib
)
test_packages=(
  clang-format python3-numpy python3-scipy
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib binutils-arm-none-eabi
  qemu-system-arm
  clang libclang-rt-14-dev
  slurm-wlm munge
  stress-ng
)

packages=("${run_packages[@]}")
case "${1:-}" in
  "") ;;
  --tests) packages+=("${test_packages[@]}") ;;
  *) echo "usage: bash scripts/setup.sh [--tests]" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
# The tests that need a daemon installed here (munge, slurmctld, slurmd) start their own
# instance with their own configuration, ports and sockets, and stop it.
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
