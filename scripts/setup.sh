#!/usr/bin/env bash
# Installs the Debian 12 packages this project needs, and only those that are
# missing. Safe to run again: when everything is present it does nothing.
#   scripts/setup.sh            build + test dependencies
set -euo pipefail

packages=(
  cmake g++ make pkg-config      # build
  libeigen3-dev                  # Eigen 3.4: fixed-size linear algebra
  libceres-dev                   # Ceres 2.1: ceres::Jet autodiff, GradientProblem
  coinor-libipopt-dev            # Ipopt 3.11: constrained NMPC (nmpc::ipopt)
  libgtest-dev                   # GoogleTest: unit tests
  catch2                         # Catch2 v2: benchmarks
  libcli11-dev                   # CLI11: command lines
  libyaml-cpp-dev                # yaml-cpp: scenario files (scenarios/*.yaml)
  libtbb-dev                     # oneTBB: the sweeps' thread pool (nmpc_compare --sweep)
  gnuplot-nox                    # plots of the comparison (PNG, no X needed)
  clang libclang-rt-14-dev       # libFuzzer targets (scripts/fuzz.sh)
  valgrind                       # instruction counts (scripts/profile.sh)
  liburdfdom-dev                 # urdfdom 3.0: robots from URDF files (nmpc::urdf)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} Debian packages are present"
  exit 0
fi

echo "setup: missing Debian packages: ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
    SUDO=sudo
  else
    echo "setup: not root. Run this once, then run the command again:" >&2
    echo "  sudo apt-get update && sudo apt-get install -y --no-install-recommends ${missing[*]}" >&2
    exit 1
  fi
else
  SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
# An index that has never been fetched makes install fail to find anything.
if [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v -e lock -e partial)" ] || \
   ! apt-cache show "${missing[0]}" >/dev/null 2>&1; then
  $SUDO apt-get update -q
fi
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
