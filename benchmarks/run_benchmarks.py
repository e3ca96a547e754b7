"""Benchmark: median time of one 1800-step simulation from C++ and from Python, and FASTSim 3 on
its class-8 truck over the HHDDT cruise cycle (1800 steps) in the same run, with the ratio per
simulated step. Figures, not a test: nothing here passes or fails.

    cmake --build build/cpp --target hes_bench      # (scripts/test.sh builds it)
    pip install -r benchmarks/requirements.txt      # fastsim==3.1.0, the peer
    python benchmarks/run_benchmarks.py [--repeats N]
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

import hes
from hes import _core

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))


def median_of(fn, repeats):
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def cpp_figures(repeats):
    binary = REPO / "build" / "cpp" / "hes_bench"
    if not binary.exists():
        raise SystemExit(f"{binary} missing: build it with `cmake --build build/cpp --target hes_bench`")
    return json.loads(subprocess.run([str(binary), str(repeats)], capture_output=True, text=True, check=True).stdout)


def python_figures(repeats):
    vehicle_json = hes.default_vehicle_text()
    cycle_frame = pd.read_csv(pd.io.common.StringIO(hes.default_cycle_text()), comment="#")
    vehicle, v_record = hes.load_vehicle(None)
    cycle, c_record = hes.load_cycle(None)
    records = [v_record, c_record]
    return {
        # Everything a user pays for: parse + validate the vehicle and the DataFrame, run, wrap results.
        "simulate_full_call_s": median_of(lambda: hes.simulate(vehicle_json, cycle_frame), repeats),
        # The core call from Python with inputs already loaded (steps returned as a numpy array).
        "core_call_with_steps_s": median_of(lambda: _core.run_loaded(vehicle, cycle, records).steps, repeats),
        "core_call_summary_only_s": median_of(lambda: _core.run_loaded(vehicle, cycle, records, record_steps=False), repeats),
        "steps": cycle.steps,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    cpp = cpp_figures(max(args.repeats, 200))
    py = python_figures(args.repeats)
    try:
        from fastsim_peer import time_fastsim
        peer = time_fastsim(n_steps=1800, repeats=max(20, args.repeats // 10))
    except RuntimeError as e:
        peer = None
        print(f"FASTSim not measured: {e}")
    steps = cpp["steps"]
    rows = [
        ("HES C++ simulate (per-step table)", cpp["median_s_with_steps"], steps),
        ("HES C++ simulate (summary only)", cpp["median_s_summary_only"], steps),
        ("HES Python hes.simulate (JSON + DataFrame in, DataFrame out)", py["simulate_full_call_s"], steps),
        ("HES Python core call, inputs loaded (steps as numpy)", py["core_call_with_steps_s"], steps),
        ("HES Python core call, inputs loaded (summary only)", py["core_call_summary_only_s"], steps),
    ]
    if peer:
        rows.append((f"FASTSim {peer['fastsim_version']} SimDrive.run (class-8 truck, HHDDT cruise)",
                     peer["median_s"], peer["n_steps"]))
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, hes {hes.__version__}")
    print("| run | steps | median per run | per step | FASTSim per step / this per step |")
    print("|---|---|---|---|---|")
    peer_per_step = peer["median_s"] / peer["n_steps"] if peer else None
    for name, seconds, n in rows:
        per_step = seconds / n
        ratio = f"{peer_per_step / per_step:.1f}x" if peer_per_step else "-"
        print(f"| {name} | {n} | {seconds * 1e3:.3f} ms | {per_step * 1e6:.3f} us | {ratio} |")


if __name__ == "__main__":
    main()
