"""Benchmark of hes.batch: runs per second for N summary-only runs of the default vehicle on its
cycle (the embedded truck and demonstration cycle), on one thread, on all local cores with
threads and with processes, and on a local Dask cluster, beside the C++ figure of one run
(`hes_bench`, median). Figures, not a test: nothing passes or fails, except that every backend
must give the same numbers as the serial batch (checked, printed).

    cmake --build build/cpp --target hes_bench      # (scripts/test.sh builds it)
    python benchmarks/bench_batch.py [--runs 10000] [--repeats 3]
    python benchmarks/bench_batch.py --runs 2500 --interleaved 4     # alternating pairs (shared machine)

The target of issue 7: the batch on all local cores within 25 % of (cores x the single-run C++
rate). The single-run rate is the median of several `hes_bench` readings taken before, between
and after the batch figures (each printed). The machine may be shared: each figure prints the
load average and the share of the cores other processes took while it ran (/proc/stat minus this
process tree); the verdict says "met" or "missed" only when no figure or reading was disturbed
(others above 10 % of the cores, or the single-run readings more than 15 % apart), and otherwise
"not decided", with what the figures would say.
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


def cpp_single_run_s(repeats: int = 300) -> float | None:
    """One reading of the C++ single-run time: hes_bench's median of `repeats` summary-only runs
    (its own batch figures cut to 2 runs)."""
    binary = REPO / "build" / "cpp" / "hes_bench"
    if not binary.exists():
        print(f"{binary} missing: build it with `cmake --build build/cpp --target hes_bench`; C++ figure skipped")
        return None
    out = subprocess.run([str(binary), str(repeats), "2"], capture_output=True, text=True, check=True).stdout
    return json.loads(out)["median_s_summary_only"]


def _busy_jiffies() -> tuple[float, float] | None:
    """(busy, total) CPU seconds of the whole machine since boot from /proc/stat (busy: user,
    nice, system, irq, softirq, steal), or None where /proc/stat is absent."""
    try:
        with open("/proc/stat") as f:
            fields = [float(x) for x in f.readline().split()[1:]]
    except OSError:
        return None
    tick = os.sysconf("SC_CLK_TCK")
    user, nice, system, idle, iowait, irq, softirq = fields[:7]
    steal = fields[7] if len(fields) > 7 else 0.0
    busy = user + nice + system + irq + softirq + steal
    return busy / tick, (busy + idle + iowait) / tick


def _tree_cpu_s() -> float:
    """CPU seconds of this process, its reaped children and every live descendant with its own
    reaped children (the process and Dask backends' workers are descendants, through the
    forkserver or the nannies)."""
    total = sum(os.times()[:4])
    tick = os.sysconf("SC_CLK_TCK")
    parent, cpu = {}, {}
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                rest = f.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        pid = int(entry)
        parent[pid] = int(rest[1])
        cpu[pid] = sum(int(x) for x in rest[11:15]) / tick  # utime stime cutime cstime
    me = os.getpid()
    for pid in parent:
        p, seen = parent[pid], 0
        while p > 1 and p != me and seen < 64:
            p, seen = parent.get(p, 0), seen + 1
        if p == me and pid != me:
            total += cpu[pid]
    return total


class Window:
    """What else ran on the machine while a figure was measured: the CPU seconds of every other
    process (the machine's busy time from /proc/stat minus this process's and its reaped
    children's) as a share of (cores x wall time). A figure is *disturbed* when others took more
    than DISTURBED of the cores' time: its rate says more about the neighbours than about hes."""

    DISTURBED = 0.10

    def __enter__(self):
        self.t = time.perf_counter()
        self.own = _tree_cpu_s()
        self.machine = _busy_jiffies()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t
        after = _busy_jiffies()
        own = _tree_cpu_s() - self.own
        if self.machine is None or after is None or self.wall <= 0:
            self.others = None
        else:
            cores = os.cpu_count() or 1
            self.others = max(0.0, (after[0] - self.machine[0]) - own) / (cores * self.wall)
        return False

    @property
    def disturbed(self) -> bool:
        return self.others is None or self.others > self.DISTURBED

    def text(self) -> str:
        return "others ?" if self.others is None else f"others {self.others * 100:.0f} % of the cores"


class SingleRun:
    """The C++ single-run time, read several times during the benchmark (before, between and
    after the batch figures): the verdict uses the median of all readings, and each reading is
    printed with what else ran meanwhile."""

    def __init__(self):
        self.readings: list[tuple[float, Window]] = []

    def read(self, label: str) -> None:
        with Window() as w:
            t = cpp_single_run_s()
        if t is not None:
            self.readings.append((t, w))
            print(f"  hes_bench single run ({label}): {t * 1e3:.4f} ms ({w.text()})")

    @property
    def median_s(self) -> float | None:
        return statistics.median(t for t, _ in self.readings) if self.readings else None

    @property
    def spread(self) -> float:
        times = [t for t, _ in self.readings]
        return max(times) / min(times) - 1 if len(times) > 1 else 0.0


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
    """(median wall s, best wall s, median CPU s of this process, last frame, the repeats'
    windows)."""
    times, cpu, frame, windows = [], [], None, []
    for _ in range(repeats):
        before = load()
        c = time.process_time()
        with Window() as w:
            frame = hes.batch(runs, progress=False, **options)
        times.append(w.wall)
        cpu.append(time.process_time() - c)
        windows.append(w)
        shown = {k: (v if k != "scheduler" else "client") for k, v in options.items()}
        print(f"    {shown}: {len(runs) / times[-1]:.0f} runs/s, this process's CPU {cpu[-1] / len(runs) * 1e6:.0f} us/run "
              f"(load before {before}, after {load()}; {w.text()})")
    return statistics.median(times), min(times), statistics.median(cpu), frame, windows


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
    single = SingleRun()
    for i in range(3):
        single.read(f"before, {i + 1} of 3")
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
            med, best, cpu, frame, windows = timed_batch(runs, args.repeats, **options)
        finally:
            if client is not None:
                client.close()
                cluster.close()
        single.read(f"after {name}")
        same = None
        if reference is None:
            reference = frame
        else:
            try:
                pd.testing.assert_frame_equal(frame, reference)
                same = True
            except AssertionError:
                same = False
        results[name] = (label, med, best, same, cpu, windows)

    cpp = single.median_s  # every reading: before, between and after the batch figures
    print()
    print("| where | runs/s (median) | runs/s (best) | wall per run | CPU per run (this process) "
          "| vs cores x C++ single-run rate | vs core simulate_many now | same numbers as serial |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    if cpp:
        print(f"| C++ `hes_bench`, one run (summary only; median of {len(single.readings)} readings, each a median of 300) "
              f"| {1 / cpp:.0f} | | {cpp * 1e3:.3f} ms | | "
              f"1 core: 100 % | | |")
    for n in ceiling:
        print(f"| core `simulate_many` (C++ pool, summary_table out), {n} thread(s), {args.runs // 4} runs | {ceiling[n]:.0f} | | "
              f"{1e3 / ceiling[n]:.3f} ms | {core_cpu[n] * 1e3:.3f} ms | "
              + (f"{ceiling[n] / (n / cpp) * 100:.0f} % of {n} x C++" if cpp else "-") + " | 100 % | |")
    for name, (label, med, best, same, cpu, _) in results.items():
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
        verdict(cores, single, results, args.runs)


def verdict(cores: int, single: SingleRun, results: dict, runs: int) -> None:
    """The issue-7 target: the batch on all cores >= 75 % of (cores x the C++ single-run rate),
    the rate being the median of the hes_bench readings taken through this benchmark. "met" or
    "missed" only from undisturbed figures (Window); otherwise the figures are printed and the
    verdict is "not decided"."""
    cpp = single.median_s
    target = cores / cpp * 0.75
    times = ", ".join(f"{t * 1e3:.4f}" for t, _ in single.readings)
    print(f"\nC++ single run: median {cpp * 1e3:.4f} ms of {len(single.readings)} hes_bench readings ({times} ms; "
          f"spread {single.spread * 100:.0f} %); target >= 75 % of {cores} x {1 / cpp:.0f} = {target:.0f} runs/s.")
    parallel = {n: r for n, r in results.items() if n != "serial"}
    if not parallel:
        return
    name, (label, med, *_rest, windows) = max(parallel.items(), key=lambda item: runs / item[1][1])
    rate = runs / med
    quiet = [w for w in windows if not w.disturbed]
    readings_quiet = [w for _, w in single.readings if not w.disturbed]
    share = rate / (cores / cpp)
    print(f"Best parallel median: {label}: {rate:.0f} runs/s = {share * 100:.1f} % of {cores} x the single-run rate "
          f"({', '.join(w.text() for w in windows)}).")
    disturbed = len(quiet) < len(windows) or len(readings_quiet) < len(single.readings) or single.spread > 0.15
    result = "met" if rate >= target else f"missed by {(1 - rate / target) * 100:.0f} %"
    if disturbed:
        print(f"Target not decided: the machine was disturbed ({len(windows) - len(quiet)} of {len(windows)} batch figures "
              f"and {len(single.readings) - len(readings_quiet)} of {len(single.readings)} single-run readings had other "
              f"processes above {Window.DISTURBED * 100:.0f} % of the cores, single-run spread {single.spread * 100:.0f} %); "
              f"on these figures it would read \"{result}\". Rerun on a quiet machine.")
    else:
        print(f"Target {result}.")


if __name__ == "__main__":
    main()
