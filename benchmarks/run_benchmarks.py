"""Benchmark: median time of one 1800-step simulation from C++ and from Python, and FASTSim 3 on
its class-8 truck over the HHDDT cruise cycle (1800 steps) in the same run, with the ratio per
simulated step; simulate_many's wall time for 10,000 summary-only runs on 1 and 2 threads; one
10^6-step summary-only run's time and peak memory. Figures, not a test: nothing here passes or
fails. The machine's load average is printed before and after: other work on the cores inflates
every wall time.

    cmake --build build/cpp --target hes_bench      # (scripts/test.sh builds it)
    pip install -r benchmarks/requirements.txt      # fastsim==3.1.0, the peer
    python benchmarks/run_benchmarks.py [--repeats N] [--batch-runs N]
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


BINARY = REPO / "build" / "cpp" / "hes_bench"


def _bench(*args):
    if not BINARY.exists():
        raise SystemExit(f"{BINARY} missing: build it with `cmake --build build/cpp --target hes_bench`")
    return json.loads(subprocess.run([str(BINARY), *map(str, args)], capture_output=True, text=True, check=True).stdout)


def cpp_figures(repeats, batch_runs):
    return _bench(repeats, batch_runs)


def load_average():
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def python_figures(repeats):
    vehicle_json = hes.default_vehicle_text()
    vehicle_dict = json.loads(vehicle_json)
    cycle_frame = pd.read_csv(pd.io.common.StringIO(hes.default_cycle_text()), comment="#")
    vehicle, v_record = hes.load_vehicle(None)
    cycle, c_record = hes.load_cycle(None)
    records = [v_record, c_record]
    prepared = hes.prepare()
    return {
        # Everything a user pays for: parse + validate the vehicle and the DataFrame, run, wrap results.
        "simulate_full_call_s": median_of(lambda: hes.simulate(vehicle_json, cycle_frame), repeats),
        "simulate_dict_s": median_of(lambda: hes.simulate(vehicle_dict), repeats),
        "simulate_defaults_s": median_of(lambda: hes.simulate(), repeats),
        "prepared_simulate_s": median_of(lambda: prepared.simulate(), repeats),
        # The core call from Python with inputs already loaded (steps returned as a numpy array).
        "core_call_with_steps_s": median_of(lambda: _core.run_loaded(vehicle, cycle, records).steps, repeats),
        "core_call_summary_only_s": median_of(lambda: _core.run_loaded(vehicle, cycle, records, record_steps=False), repeats),
        "steps": cycle.steps,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--batch-runs", type=int, default=10000)
    args = ap.parse_args()
    load_before = load_average()
    cpp = cpp_figures(max(args.repeats, 200), args.batch_runs)
    long_run = _bench("--long", 1000000)
    py = python_figures(args.repeats)
    prepared = hes.prepare()
    start = time.perf_counter()
    prepared.simulate_many([None] * (args.batch_runs // 10), threads=2)
    py_batch = time.perf_counter() - start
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
        ("HES C++ simulate(vehicle, ...) incl. preparation (per-step table)", cpp["median_s_unprepared_with_steps"], steps),
        ("HES Python hes.simulate (JSON + DataFrame in, DataFrame out)", py["simulate_full_call_s"], steps),
        ("HES Python hes.simulate(vehicle dict), DataFrame out", py["simulate_dict_s"], steps),
        ("HES Python hes.simulate() (embedded inputs), DataFrame out", py["simulate_defaults_s"], steps),
        ("HES Python PreparedVehicle.simulate(), DataFrame out", py["prepared_simulate_s"], steps),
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
    b1, b2 = cpp["batch_wall_s_1_thread"], cpp["batch_wall_s_2_threads"]
    print(f"\nC++ simulate_many, {cpp['batch_runs']} summary-only runs: 1 thread {b1:.3f} s, 2 threads {b2:.3f} s "
          f"(speed-up {b1 / b2:.2f}x); Python PreparedVehicle.simulate_many, {args.batch_runs // 10} runs to "
          f"summary dicts on 2 threads: {py_batch:.3f} s")
    print(f"10^6-step summary-only run: {long_run['seconds']:.3f} s ({long_run['us_per_step']:.3f} us per step), "
          f"peak RSS {long_run['peak_rss_kb_after_run'] / 1024:.1f} MiB of which the cycle itself "
          f"{(long_run['peak_rss_kb_with_cycle'] - long_run['peak_rss_kb_before_cycle']) / 1024:.1f} MiB "
          f"(peak before the run {long_run['peak_rss_kb_with_cycle'] / 1024:.1f} MiB)")
    print(f"load average before: {load_before}, after: {load_average()} (2 cores)")


if __name__ == "__main__":
    main()
