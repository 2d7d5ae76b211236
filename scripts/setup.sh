#!/usr/bin/env bash
# Installs the Debian 12 packages respira needs, only those missing (idempotent).
# Run as root on a fresh machine; a no-op when everything is there.
set -euo pipefail
PACKAGES=(
  cmake ninja-build g++ make pkg-config git ccache
  clang libclang-rt-14-dev          # libFuzzer and sanitizer runtimes (clang only recommends it)
  libeigen3-dev libceres-dev libpcl-dev libvtk9-dev libcgal-dev libopencv-dev
  libnifti2-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libtbb-dev
  libnanoflann-dev                  # k-d trees of the registration (header-only)
  python3 python3-nibabel python3-numpy   # reference reader for the NIfTI benchmark
  libssl-dev                        # SHA-256 of a fit's inputs (provenance.json)
  chromium                          # the report test renders report.html headless
  parallel                          # cohorts of fits on a workstation (GNU parallel)
)
missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if ((${#missing[@]})); then
  echo "respira setup: installing ${missing[*]}"
  if [[ $(id -u) -ne 0 ]]; then
    echo "respira setup: missing packages and not root; run as root or install: ${missing[*]}" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y --no-install-recommends "${missing[@]}"
fi
