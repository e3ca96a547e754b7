#!/usr/bin/env bash
# Sets up (scripts/setup.sh), then runs every test: the C++ suite with ctest and the Python
# suite with pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
cmake -S . -B build/cpp -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/cpp
ctest --test-dir build/cpp --output-on-failure
.venv/bin/python -m pytest tests/python
