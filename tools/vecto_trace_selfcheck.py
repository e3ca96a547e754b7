"""Configuration 2 on traces of vehicles we have no VECTO traces for: every run of a VECTO job is
first driven as VECTO drives it (hes vecto run: the mission's distance-based cycle, VECTO's
driver and shift strategy); its step table then becomes a .vmod-like time trace (time, dt, mean
speed, acceleration, grade, gear: what cycle_from_vmod reads), and that trace is replayed as
`hes vecto compare` replays VECTO's own (configuration 2: VECTO's options, our own shifting by the
given strategy, following by distance, grade by distance). The replay's CO2 g/km against the
distance-based run's is the check: the same vehicle and strategy on the trace of its own run.

    python tools/vecto_trace_selfcheck.py JOB.vecto [--declaration DIR] [--missions M ...]
        [--shift-strategy vecto|hes] [--trace-follow distance|time]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

import hes.vecto
from hes.vecto import compare as C


def trace_frame(steps: pd.DataFrame) -> pd.DataFrame:
    """A distance-based run's steps as VECTO writes a .vmod (mid-point time, dt, mean speed,
    constant acceleration, grade, gear)."""
    dt = steps["step_duration_s"].to_numpy()
    v1 = steps["speed_kmh"].to_numpy() / 3.6
    v0 = np.concatenate([[0.0], v1[:-1]])
    return pd.DataFrame({"time [s]": steps["time_s"].to_numpy() - dt / 2, "dt [s]": dt,
                         "v_act [km/h]": 1.8 * (v0 + v1), "acc [m/s^2]": (v1 - v0) / dt,
                         "grad [%]": steps["grade_percent"].to_numpy(), "Gear [-]": steps["gear"].to_numpy()})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("job")
    ap.add_argument("--declaration", default=None)
    ap.add_argument("--missions", nargs="*", default=None)
    ap.add_argument("--shift-strategy", default="vecto", choices=["vecto", "hes"])
    ap.add_argument("--trace-follow", default="distance", choices=["distance", "time"])
    args = ap.parse_args(argv)
    done = hes.vecto.run_job(args.job, args.declaration, missions=args.missions, shift_strategy=args.shift_strategy)
    options = {"impose_gears": False, "shift_strategy": args.shift_strategy, "trace_follow": args.trace_follow}
    errors = []
    print("| run | gearbox | distance run CO2 [g/km] | replay CO2 [g/km] | err [%] | distance diff [%] | reduced [s] | in the run's gear [%] |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for run in done.plan.runs:
        if run.name not in done.steps or not run.distance_based:
            continue
        steps = done.steps[run.name]
        cycle = C.cycle_from_vmod(trace_frame(steps), run.name)
        if args.trace_follow == "distance":
            cycle = C.split_rest_steps(cycle)
        road = C.simulate_on_road(run.vehicle, cycle, whtc_weights_outside_phases=run.whtc_weights, model="vecto",
                                  model_options=options)
        s = road.result.summary
        ours = s["co2_g"] / s["distance_km"]
        ref = float(done.summary.loc[done.summary["run"] == run.name, "co2_g_per_km"].iloc[0])
        err = 100 * (ours / ref - 1)
        errors.append(abs(err))
        trace_km = cycle["road_distance_m"][-1] / 1000
        st = road.result.steps
        low = (st["target_speed_kmh"] - st["speed_kmh"]).to_numpy() > C.REDUCED_SPEED_TOLERANCE_KMH
        gb = run.vehicle["gearbox"]
        print(f"| {run.name} | {gb.get('type')} {len(gb['gears'])}-speed, TI {gb.get('traction_interruption_s')} s | {ref:.2f} | {ours:.2f} | "
              f"{err:+.2f} | {100 * (s['distance_km'] / trace_km - 1):+.3f} | {st['step_duration_s'].to_numpy()[low].sum():.0f} | "
              f"{C.gear_agreement_percent(st, cycle):.1f} |")
    if errors:
        print(f"\nmean absolute error {np.mean(errors):.3f} %, max {np.max(errors):.3f} % over {len(errors)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
