"""Benchmark of hes.batch: runs per second for N summary-only runs of the default vehicle on its
cycle (the embedded truck and demonstration cycle), on one thread, on all local cores with
threads and with processes, and on a local Dask cluster, beside the C++ figure of one run
(`hes_bench`, median). Figures, not a test: nothing passes or fails, except that every backend
must give the same numbers as the serial batch (checked, printed).

    cmake --build build/cpp --target hes_bench      # (scripts/test.sh builds it)
    python benchmarks/bench_batch.py [--runs 10000] [--repeats 3]
    python benchmarks/bench_batch.py --runs 2500 --interleaved 4     # alternating pairs (shared machine)

The target of issue 7: the batch on all local cores within 25 % of (cores x the single-run C++
rate). The machine may be shared: the load average is printed before and after each figure.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

import pandas as pd

import hes
from hes import _core, batch_runs

REPO = Path(__file__).resolve().parent.parent


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def cpp_single_run_s() -> float | None:
    binary = REPO / "build" / "cpp" / "hes_bench"
    if not binary.exists():
        print(f"{binary} missing: build it with `cmake --build build/cpp --target hes_bench`; C++ figure skipped")
        return None
    out = subprocess.run([str(binary), "500"], capture_output=True, text=True, check=True).stdout
    return json.loads(out)["median_s_summary_only"]


def _prepared_inputs():
    vehicle, v_record = hes.load_vehicle(None)
    cycle, c_record = hes.load_cycle(None)
    prepared = _core.prepare(vehicle, v_record, (1 / 3, 1 / 3, 1 / 3), "paper", [])
    return prepared, cycle, c_record


def core_throughput(runs: int, threads: int) -> tuple[float, float]:
    """(runs per second, CPU s per run) of the core's own simulate_many as the batch calls it
    (C++ thread pool, the summary numbers out as one array, `summary_table`), at the machine's
    load of the moment: the ceiling of a batch."""
    prepared, cycle, record = _prepared_inputs()
    t, c = time.perf_counter(), time.process_time()
    prepared.summary_table([cycle] * runs, [], threads, False)
    return runs / (time.perf_counter() - t), (time.process_time() - c) / runs


def python_breakdown(repeats: int = 300) -> dict:
    """Median cost of each part of one batch run on one thread (seconds)."""
    prepared, cycle, record = _prepared_inputs()

    def median(fn):
        for _ in range(10):
            fn()
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        return statistics.median(times)

    output = prepared.run(cycle, record, {}, False)
    text = output.summary_json()
    document = batch_runs._loads(text)
    return {
        "core run (prepared vehicle, summary only)": median(lambda: prepared.run(cycle, record, {}, False)),
        "summary document to JSON text (C++ summary_json)": median(output.summary_json),
        f"JSON text to dict ({batch_runs._loads.__module__}.loads)": median(lambda: batch_runs._loads(text)),
        "flatten to columns": median(lambda: batch_runs.flatten_document(document)),
        "core run with its summary numbers as an array (summary_table, what the batch calls)":
            median(lambda: prepared.summary_table([cycle], [], 1, False)),
    }


def timed_batch(runs, repeats, **options):
    """(median wall s, best wall s, median CPU s of this process, last frame)."""
    times, cpu, frame = [], [], None
    for _ in range(repeats):
        before = load()
        t, c = time.perf_counter(), time.process_time()
        frame = hes.batch(runs, progress=False, **options)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        shown = {k: (v if k != "scheduler" else "client") for k, v in options.items()}
        print(f"    {shown}: {len(runs) / times[-1]:.0f} runs/s, this process's CPU {cpu[-1] / len(runs) * 1e6:.0f} us/run "
              f"(load before {before}, after {load()})")
    return statistics.median(times), min(times), statistics.median(cpu), frame


def interleaved(runs: int, rounds: int) -> None:
    """On a shared machine the load changes between figures: here each pair is measured in
    alternation, `rounds` times, and the best and median are printed. (1) One thread: the core's
    own simulate_many, one prepared.run per run without the JSON text, and hes.batch, in wall
    and CPU time of this process. (2) hes.batch on all cores with threads and with processes."""
    cores = batch_runs._default_workers()
    prepared, cycle, record = _prepared_inputs()

    def loop():
        for _ in range(runs):
            prepared.run(cycle, record, {}, False)

    cases = {"core simulate_many (JSON text out)": lambda: prepared.summaries_many([cycle] * runs, [record] * runs, [], 1, False),
             "core simulate_many (summary_table: numbers out, as the batch)":
                 lambda: prepared.summary_table([cycle] * runs, [], 1, False),
             "core run, summary only (no JSON text)": loop,
             "hes.batch, one thread": lambda: hes.batch([{}] * runs, workers=1, progress=False)}
    wall, cpu = {k: [] for k in cases}, {k: [] for k in cases}
    for _ in range(rounds):
        for name, fn in cases.items():
            t, c = time.perf_counter(), time.process_time()
            fn()
            wall[name].append((time.perf_counter() - t) / runs)
            cpu[name].append((time.process_time() - c) / runs)
    print(f"\nInterleaved, one thread, {runs} runs x {rounds} rounds (load now {load()}):")
    print("| what | wall per run, best | wall per run, median | CPU per run, best | CPU per run, median |")
    print("|---|---:|---:|---:|---:|")
    for name in cases:
        w, c = sorted(wall[name]), sorted(cpu[name])
        print(f"| {name} | {w[0] * 1e6:.0f} us | {w[len(w) // 2] * 1e6:.0f} us | {c[0] * 1e6:.0f} us | {c[len(c) // 2] * 1e6:.0f} us |")
    rates = {"threads": [], "processes": []}
    for _ in range(rounds):
        for backend in rates:
            t = time.perf_counter()
            hes.batch([{}] * (runs * 2), workers=cores, backend=backend, progress=False)
            rates[backend].append(runs * 2 / (time.perf_counter() - t))
    print(f"\nInterleaved, {cores} workers, {runs * 2} runs x {rounds} rounds (load now {load()}):")
    print("| backend | runs/s, best | runs/s, median | all |")
    print("|---|---:|---:|---|")
    for backend, r in rates.items():
        r = sorted(r)
        print(f"| {backend} | {r[-1]:.0f} | {r[len(r) // 2]:.0f} | {', '.join(f'{x:.0f}' for x in r)} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--backends", default="serial,threads,processes,dask")
    ap.add_argument("--interleaved", type=int, default=0, metavar="ROUNDS",
                    help="instead: the alternating comparisons of interleaved() with --runs runs, ROUNDS rounds")
    args = ap.parse_args()
    if args.interleaved:
        interleaved(args.runs, args.interleaved)
        return
    cores = batch_runs._default_workers()
    runs = [{}] * args.runs  # the default vehicle on its cycle, summary only
    print(f"machine: {platform.machine()}, {cores} usable cores, python {platform.python_version()}, hes {hes.__version__}, "
          f"parser {batch_runs._loads.__module__}; load {load()}")
    cpp = cpp_single_run_s()
    parts = python_breakdown()
    measured = {1: core_throughput(args.runs // 4, 1), cores: core_throughput(args.runs // 4, cores)}
    ceiling = {n: rate for n, (rate, _) in measured.items()}
    core_cpu = {n: cpu for n, (_, cpu) in measured.items()}
    print(f"core simulate_many ceiling now: {ceiling[1]:.0f} runs/s on 1 thread, {ceiling[cores]:.0f} on {cores}; "
          f"CPU {core_cpu[1] * 1e6:.0f} and {core_cpu[cores] * 1e6:.0f} us/run (load {load()})")
    results = {}
    wanted = args.backends.split(",")
    configs = {"serial": ("one thread", dict(workers=1)),
               "threads": (f"threads, {cores} workers", dict(workers=cores, backend="threads")),
               "processes": (f"processes, {cores} workers", dict(workers=cores, backend="processes")),
               "dask": (f"Dask LocalCluster, {cores} worker processes (cluster start included)",
                        dict(workers=cores, backend="dask"))}
    if "dask" in wanted:
        wanted.append("dask_running")
    reference = None
    for name in wanted:
        cluster = client = None
        if name == "dask_running":
            from distributed import Client, LocalCluster

            cluster = LocalCluster(n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=40)
            client = Client(cluster)
            label, options = (f"Dask LocalCluster, {cores} worker processes (already running)",
                              dict(backend="dask", scheduler=client))
        else:
            label, options = configs[name]
        print(f"  {label}:")
        try:
            med, best, cpu, frame = timed_batch(runs, args.repeats, **options)
        finally:
            if client is not None:
                client.close()
                cluster.close()
        same = None
        if reference is None:
            reference = frame
        else:
            try:
                pd.testing.assert_frame_equal(frame, reference)
                same = True
            except AssertionError:
                same = False
        results[name] = (label, med, best, same, cpu)

    print()
    print("| where | runs/s (median) | runs/s (best) | wall per run | CPU per run (this process) "
          "| vs cores x C++ single-run rate | vs core simulate_many now | same numbers as serial |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    if cpp:
        print(f"| C++ `hes_bench`, one run (summary only, median of 500) | {1 / cpp:.0f} | | {cpp * 1e3:.3f} ms | | "
              f"1 core: 100 % | | |")
    for n in ceiling:
        print(f"| core `simulate_many` (C++ pool, summary_table out), {n} thread(s), {args.runs // 4} runs | {ceiling[n]:.0f} | | "
              f"{1e3 / ceiling[n]:.3f} ms | {core_cpu[n] * 1e3:.3f} ms | "
              + (f"{ceiling[n] / (n / cpp) * 100:.0f} % of {n} x C++" if cpp else "-") + " | 100 % | |")
    for name, (label, med, best, same, cpu) in results.items():
        rate, best_rate = args.runs / med, args.runs / best
        n = 1 if name == "serial" else cores
        share = f"{rate / (n / cpp) * 100:.0f} % of {n} x C++" if cpp else "-"
        cpu_text = f"{cpu / args.runs * 1e3:.3f} ms" if name in ("serial", "threads") else "(in workers)"
        print(f"| hes.batch, {label}, {args.runs} runs | {rate:.0f} | {best_rate:.0f} | {med / args.runs * 1e3:.3f} ms | "
              f"{cpu_text} | {share} | {rate / ceiling[n] * 100:.0f} % | "
              f"{'(reference)' if same is None else ('yes' if same else 'NO')} |")
    print()
    print("One run on one thread, by part (median):")
    for part, seconds in parts.items():
        print(f"- {part}: {seconds * 1e6:.0f} us")
    if cpp:
        target = cores / cpp * 0.75
        best_parallel = max((args.runs / results[n][1] for n in results if n != "serial"), default=None)
        if best_parallel:
            verdict = "met" if best_parallel >= target else f"missed by {(1 - best_parallel / target) * 100:.0f} %"
            print(f"\nTarget (>= 75 % of {cores} x {1 / cpp:.0f} = {target:.0f} runs/s): best parallel median "
                  f"{best_parallel:.0f} runs/s, {verdict}.")


if __name__ == "__main__":
    main()
