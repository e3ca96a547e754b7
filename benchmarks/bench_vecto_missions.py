"""Wall time of `hes vecto run`'s runs: one VECTO declaration mission run (default: Long Haul,
reference loading of the 40 t example job, VECTO's driver on the 108 km mission cycle) on one
thread, repeated, and the whole job's six runs on the thread pool. Prints figures; asserts nothing.

    python benchmarks/bench_vecto_missions.py [--job JOB.vecto] [--declaration DIR] [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import hes.vecto

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference" / "vecto"


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--job", default=str(REFERENCE / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"))
    p.add_argument("--declaration", default=str(REFERENCE / "declaration"))
    p.add_argument("--mission", default="LongHaul")
    p.add_argument("--loading", default="reference")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--shift-strategy", default=None)
    args = p.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    single = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        done = hes.vecto.run_job(args.job, args.declaration, missions=[args.mission], loadings=[args.loading],
                                 record_steps=False, workers=1, shift_strategy=args.shift_strategy)
        single.append(time.perf_counter() - start)
    row = done.summary.iloc[0]
    sim = done.document["runs"][0]["wall_time_s"]
    print(f"{args.mission} {args.loading}: {row['distance_km']:.3f} km, {row['time_s']:.1f} s driven, "
          f"{done.results[row['run']].summary['steps']} steps")
    print(f"one run, one thread, whole call (plan, cycle, prepare, simulate): best {min(single):.3f} s, "
          f"median {statistics.median(single):.3f} s over {args.repeat}; the simulation alone {sim:.3f} s (last call)")
    start = time.perf_counter()
    whole = hes.vecto.run_job(args.job, args.declaration, record_steps=True, shift_strategy=args.shift_strategy)
    print(f"whole job, {len(whole.summary)} runs with step tables, {whole.document['options']['workers']} threads: "
          f"{time.perf_counter() - start:.3f} s")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
