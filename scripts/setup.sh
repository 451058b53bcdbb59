#!/usr/bin/env bash
# Installs everything the project needs on a fresh Debian 12 machine (run as root or with sudo)
# and builds it into build/. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake git pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools glslang-tools spirv-tools
  libeigen3-dev libopencv-dev nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev libssl-dev zlib1g-dev
  python3-torch python3-torchvision python3-opencv python3-numpy python3-pil python3-dev pybind11-dev
  clang-14 libclang-rt-14-dev
)
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDYTANVO_PYTHON=/usr/bin/python3
cmake --build build -j"$(nproc)"
