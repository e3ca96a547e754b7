#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian machine: the C++ libraries from apt, a virtual environment
# in .venv with the build tools, and the hes package (C++ core, Python API, both command lines)
# built from this checkout. Re-running only rebuilds what changed.
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(g++ libeigen3-dev nlohmann-json3-dev libcli11-dev libgtest-dev)
missing=()
for p in "${apt_packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -r requirements-dev.txt
.venv/bin/python -m pip install -q --disable-pip-version-check --no-build-isolation .
