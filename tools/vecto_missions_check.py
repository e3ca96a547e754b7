"""The 40 t declaration job's six runs on VECTO's own mission cycles (.vdri) with VECTO's driver,
against VECTO 3.0.1's .vsum and .vmod (docs/vecto.md, "Missions with VECTO's driver").

    python tools/vecto_missions_check.py [--shared ../shared] [--driver vecto|trace]

For each run: CO2 [g/km], distance and driving time against the .vsum (time as VECTO counts it:
from the first step's mid-point to the last one's, so half of the first and last step are left
out), the brake energy against its Ebrake, and the speed over distance against the .vmod (mean
absolute difference; share of distance where each brakes). The vehicle comes from the .vecto
alone (hes.vecto.importer, no .vmod); the gears are the model's own shift strategy.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

import hes
from hes.vecto import files, importer, mission_cycle

REPO = pathlib.Path(__file__).resolve().parents[1]
VMOD_LOADING = {"empty": "EmptyLoading", "reference": "ReferenceLoad", "full": "FullLoading"}


def _vecto_duration(steps) -> float:
    dt = steps["step_duration_s"].to_numpy()
    return float(dt.sum() - 0.5 * (dt[0] + dt[-1]))


def check(shared: pathlib.Path, driver: str = "vecto") -> list[dict]:
    job = shared / "reference/vecto/40t-long-haul-truck/40t_Long_Haul_Truck.vecto"
    results = job.parent / "results-vecto-3.0.1"
    runs = importer.load_job(job, shared / "reference/vecto/declaration")
    vsum = files.read_vsum(results / "40t_Long_Haul_Truck.vsum")
    out = []
    for run in runs:
        row = next(r for r in vsum if r["Cycle [-]"] == run.cycle_path.name and abs(r["Loading [kg]"] - run.payload_kg) < 0.5)
        cycle = mission_cycle(run.cycle_path)
        res = hes.simulate(run.vehicle, cycle, model="vecto", whtc_weights_outside_phases=run.whtc_weights, driver=driver)
        s, steps = res.summary, res.steps
        vmod = files.read_vmod(results / f"40t_Long_Haul_Truck_{run.mission}{VMOD_LOADING[run.loading]}.vmod")
        # Speed over distance: ours at VECTO's step ends (v_act is VECTO's step mean; compare means).
        ours_s = steps["distance_m"].to_numpy()
        ours_v = steps["speed_kmh"].to_numpy()
        ours_mean = 0.5 * (ours_v + np.concatenate([[0.0], ours_v[:-1]]))
        vd, vv = vmod["dist [m]"].to_numpy(), vmod["v_act [km/h]"].to_numpy()
        ours_at = np.interp(vd, ours_s, ours_mean)
        moving = vv > 1
        brake_ours = steps["brake_kw"].to_numpy() > 1e-3
        ds_ours = np.diff(np.concatenate([[0.0], ours_s]))
        ds_vecto = np.diff(np.concatenate([[0.0], vd]))
        out.append({
            "run": run.name,
            "co2_vecto": row["CO2 [g/km]"], "co2_ours": s["co2_g_per_km"],
            "km_vecto": row["distance [km]"], "km_ours": s["distance_km"],
            "time_vecto": row["time [s]"], "time_ours": _vecto_duration(steps),
            "brake_vecto_kwh": row["Ebrake [kWh]"], "brake_ours_kwh": s["energy_kwh"]["brake"],
            "speed_mae_kmh": float(np.mean(np.abs(ours_at[moving] - vv[moving]))),
            "brake_share_vecto": float(ds_vecto[vmod["Pbrake [kW]"].to_numpy() > 1e-3].sum() / vd[-1]),
            "brake_share_ours": float(ds_ours[brake_ours].sum() / ours_s[-1]),
            "full_load_s": s["reduced_speed"]["time_s"],
        })
    return out


def table(rows: list[dict]) -> str:
    pct = lambda a, b: 100 * (a / b - 1)  # noqa: E731
    lines = ["| run | CO2 VECTO [g/km] | CO2 ours | diff [%] | distance diff [%] | time VECTO [s] | time ours [s] | "
             "diff [%] | Ebrake VECTO / ours [kWh] | braking share of distance VECTO / ours | speed MAE [km/h] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['co2_vecto']:.2f} | {r['co2_ours']:.2f} | {pct(r['co2_ours'], r['co2_vecto']):+.2f} | "
                     f"{pct(r['km_ours'], r['km_vecto']):+.4f} | {r['time_vecto']:.1f} | {r['time_ours']:.1f} | "
                     f"{pct(r['time_ours'], r['time_vecto']):+.2f} | {r['brake_vecto_kwh']:.2f} / {r['brake_ours_kwh']:.2f} | "
                     f"{100 * r['brake_share_vecto']:.1f} % / {100 * r['brake_share_ours']:.1f} % | {r['speed_mae_kmh']:.2f} |")
    co2 = [abs(pct(r["co2_ours"], r["co2_vecto"])) for r in rows]
    lines.append("")
    lines.append(f"CO2: max |diff| {max(co2):.2f} %, mean absolute {np.mean(co2):.2f} %")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared", default=str(REPO.parent / "shared"), help="the shared folder with reference/vecto")
    p.add_argument("--driver", default="vecto", choices=("vecto", "trace"))
    args = p.parse_args(argv)
    shared = pathlib.Path(args.shared)
    if not (shared / "reference/vecto/40t-long-haul-truck").is_dir():
        sys.stderr.write(f"vecto_missions_check: no VECTO reference under {shared}\n")
        return 2
    sys.stdout.write(table(check(shared, args.driver)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
