#!/usr/bin/env bash
# Sets up (scripts/setup.sh), then runs every test: the C++ suite with ctest and the Python
# suite with pytest (with Debian's chromium for the HTML report test, installed when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/cpp
ctest --test-dir build/cpp --output-on-failure
bash scripts/install-chromium.sh   # the headless browser of the report test
.venv/bin/python -m pytest tests/python
