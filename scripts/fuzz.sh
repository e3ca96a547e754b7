#!/usr/bin/env bash
# Builds the libFuzzer harnesses (cmake -DHES_FUZZ=ON, clang, address + undefined-behaviour
# sanitizers) and runs each C++ harness and each atheris harness of the Python loaders for
# SECONDS (default 60) from the seed corpus in fuzz/corpus/<harness>/ plus the project's bad-input
# files (tests/data/bad/), the regression inputs of earlier findings (tests/data/fuzz/) and, for
# the VECTO readers, the reference files in ../shared when present. New corpus entries go to a
# scratch folder (build/fuzz-work/), never into the repo. A finding stops the harness, writes the
# input to build/fuzz-work/<harness>-crash-* and fails the script.
#   bash scripts/fuzz.sh [SECONDS] [HARNESS...]
# FUZZ_JOBS=N runs N harnesses at a time (default 1; CI uses 2 on its 2 cores: each harness is
# one single-threaded process, so the five take 3 x SECONDS of wall time instead of 5 x SECONDS).
# FUZZ_RUNS=N stops each harness after N executions instead (with SECONDS as the time limit).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
jobs=${FUZZ_JOBS:-1}
bash scripts/install-fuzz.sh
export PATH="$PWD/.venv/bin:$PATH"
CXX=clang++ cmake -S . -B build/fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHES_FUZZ=ON >/dev/null
cmake --build build/fuzz
work=build/fuzz-work
mkdir -p "$work"
harnesses=("$@")
((${#harnesses[@]})) || harnesses=(fuzz_vehicle_json fuzz_cycle_csv fuzz_simulate py_native py_vecto)
limits=(-max_total_time="$seconds")
[ -n "${FUZZ_RUNS:-}" ] && limits+=(-runs="$FUZZ_RUNS")

# One harness: its log in $work/<harness>.log, its exit status in $work/<harness>.status.
fuzz_one() {
  local h=$1
  mkdir -p "$work/$h" "tests/data/fuzz/$h"
  local seeds=("fuzz/corpus/$h" "tests/data/fuzz/$h") cmd
  case "$h" in
    fuzz_vehicle_json|fuzz_cycle_csv) seeds+=(tests/data/bad) ;;
    py_vecto) .venv/bin/python fuzz/python/fuzz_loaders.py seeds "$work/py_vecto_shared" >/dev/null 2>&1
              seeds+=("$work/py_vecto_shared") ;;
  esac
  case "$h" in
    py_*) cmd=(.venv/bin/python fuzz/python/fuzz_loaders.py "${h#py_}") ;;
    *) cmd=("build/fuzz/fuzz/$h") ;;
  esac
  local status=0
  "${cmd[@]}" "${limits[@]}" -print_final_stats=1 -artifact_prefix="$work/$h-" \
      "$work/$h" "${seeds[@]}" > "$work/$h.log" 2>&1 || status=$?
  echo "$status" > "$work/$h.status"
}

started=$(date +%s)
running=0
for h in "${harnesses[@]}"; do
  if ((running >= jobs)); then wait -n || true; running=$((running - 1)); fi
  echo "fuzz: $h for ${seconds} s${FUZZ_RUNS:+ or $FUZZ_RUNS executions}"
  rm -f "$work/$h.status"
  fuzz_one "$h" &
  running=$((running + 1))
done
wait || true
status=0
for h in "${harnesses[@]}"; do
  if [ "$(cat "$work/$h.status" 2>/dev/null || echo 1)" != 0 ]; then
    echo "fuzz: $h FOUND A PROBLEM (log $work/$h.log, input $work/$h-crash-*):"; tail -n 30 "$work/$h.log"; status=1
  fi
  execs=$(grep -E "^stat::number_of_executed_units" "$work/$h.log" | tail -n 1 | awk '{print $2}')
  rate=$(grep -E "^stat::average_exec_per_sec" "$work/$h.log" | tail -n 1 | awk '{print $2}')
  secs=$(grep -oE "Done [0-9]+ runs in [0-9]+ second" "$work/$h.log" | tail -n 1 | awk '{print $5}')
  echo "fuzz: $h: ${execs:-?} executions in ${secs:-?} s (${rate:-?} exec/s)"
done
echo "fuzz: ${#harnesses[@]} harnesses, $jobs at a time, $(( $(date +%s) - started )) s of wall time"
exit $status
