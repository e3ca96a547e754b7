#!/usr/bin/env bash
# Builds the libFuzzer harnesses (cmake -DHES_FUZZ=ON, clang, address + undefined-behaviour
# sanitizers) and runs each C++ harness and each atheris harness of the Python loaders for
# SECONDS (default 60) from the seed corpus in fuzz/corpus/<harness>/ plus the project's bad-input
# files (tests/data/bad/), the regression inputs of earlier findings (tests/data/fuzz/) and, for
# the VECTO readers, the reference files in ../shared when present. New corpus entries go to a
# scratch folder (build/fuzz-work/), never into the repo. A finding stops the harness, writes the
# input to build/fuzz-work/<harness>-crash-* and fails the script.
#   bash scripts/fuzz.sh [SECONDS] [HARNESS...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
bash scripts/install-fuzz.sh
export PATH="$PWD/.venv/bin:$PATH"
CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHES_FUZZ=ON >/dev/null
cmake --build build/fuzz
work=build/fuzz-work
mkdir -p "$work"
harnesses=("$@")
((${#harnesses[@]})) || harnesses=(fuzz_vehicle_json fuzz_cycle_csv fuzz_simulate py_native py_vecto)
status=0
for h in "${harnesses[@]}"; do
  mkdir -p "$work/$h" "tests/data/fuzz/$h"
  seeds=("fuzz/corpus/$h" "tests/data/fuzz/$h")
  case "$h" in
    fuzz_vehicle_json|fuzz_cycle_csv) seeds+=(tests/data/bad) ;;
    py_vecto) .venv/bin/python fuzz/python/fuzz_loaders.py seeds "$work/py_vecto_shared" >/dev/null 2>&1
              seeds+=("$work/py_vecto_shared") ;;
  esac
  case "$h" in
    py_*) cmd=(.venv/bin/python fuzz/python/fuzz_loaders.py "${h#py_}") ;;
    *) cmd=("build/fuzz/fuzz/$h") ;;
  esac
  echo "fuzz: $h for ${seconds} s"
  if ! "${cmd[@]}" -max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="$work/$h-" \
       "$work/$h" "${seeds[@]}" > "$work/$h.log" 2>&1; then
    echo "fuzz: $h FOUND A PROBLEM (log $work/$h.log, input $work/$h-crash-*):"; tail -n 30 "$work/$h.log"; status=1
  fi
  grep -E "stat::number_of_executed_units|^Done|DONE" "$work/$h.log" | tail -n 1 | sed "s/^/fuzz: $h: /" || true
done
exit $status
