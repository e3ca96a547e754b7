"""Writes the SYNTHETIC demonstration cases of `hes validate` in examples/validation/.

There are no measured tests in this repository. Each "measurement" here is a simulation of a
perturbed copy of one of the project's vehicles (CdA +5 %, a higher rolling resistance, more
auxiliary power, ...); the cases file then asks `hes validate` to simulate the unperturbed
vehicle, so the reported errors are the effect of the perturbation, not of any real test. One
case is the unperturbed vehicle itself and must come out at 0 % error. Every file written says
that it is synthetic.

    python tools/make_validation_demo.py        # rewrites examples/validation/
    hes validate examples/validation/cases.csv --out out/validation
"""
from __future__ import annotations

import copy
import json
import pathlib

import hes

REPO = pathlib.Path(__file__).resolve().parents[1]
OUT = REPO / "examples" / "validation"
TRUCK = "vehicles/generic_medium_truck_6p3l.json"
SMALL = "tests/data/small_vehicle.json"
CYCLE = "cycles/hes_demo_3phase.csv"

# id, group, vehicle, payload_fraction, what the "measured" vehicle differs in, write a series
CASES = (
    ("S1-cda+5pct", "default truck", TRUCK, 0.5, {"vehicle.cda_m2": 1.05}, True),
    ("S2-rrc+10pct-full", "default truck", TRUCK, 1.0, {"vehicle.rolling_resistance_coefficient": 1.10}, False),
    ("S3-aux+20pct-empty", "default truck", TRUCK, 0.0, {"auxiliaries.power_w": 1.20}, True),
    ("S4-small-cda-4pct-rrc+8pct", "small truck", SMALL, 0.5,
     {"vehicle.cda_m2": 0.96, "vehicle.rolling_resistance_coefficient": 1.08}, False),
    ("S5-unperturbed", "default truck", TRUCK, 0.5, {}, True),
)

BANNER = ("SYNTHETIC demonstration data, not measurements: each 'measured' value is a HES simulation of a "
          "perturbed copy of the vehicle (each perturbation is named in these notes), written by tools/make_validation_demo.py.")


def perturbed(spec: dict, factors: dict) -> dict:
    spec = copy.deepcopy(spec)
    for path, factor in factors.items():
        section, field = path.split(".")
        spec[section][field] = spec[section][field] * factor
    return spec


def describe(factors: dict) -> str:
    if not factors:
        return "none (the same simulation)"
    return " and ".join(f"{path} x {factor:g}" for path, factor in factors.items())


def main() -> None:
    (OUT / "series").mkdir(parents=True, exist_ok=True)
    rows = []
    for case_id, group, vehicle, payload, factors, with_series in CASES:
        spec = json.loads((REPO / vehicle).read_text())
        result = hes.simulate(perturbed(spec, factors), str(REPO / CYCLE), payload_fraction=payload)
        series = ""
        if with_series:
            series = f"series/{case_id}.csv"
            with open(OUT / series, "w") as f:
                f.write(f"# {BANNER}\n# case {case_id}: perturbation {describe(factors)}; payload fraction {payload:g}; "
                        f"cycle {CYCLE}\n")
                f.write("time_s,engine_speed_rpm,engine_torque_nm\n")
                for t, n, m in zip(result.steps["time_s"], result.steps["engine_speed_rpm"], result.steps["engine_torque_nm"]):
                    f.write(f"{t:g},{n:.4f},{m:.4f}\n")
        rows.append((case_id, group, f"../../{vehicle}", f"../../{CYCLE}", payload,
                     repr(result.summary["co2_g_per_km"]), series, describe(factors)))
    with open(OUT / "cases.csv", "w") as f:
        f.write(f"# {BANNER}\n")
        f.write("# The simulation side of each case is the unperturbed vehicle file named in the row; the "
                "perturbation is documentation only (hes validate does not read it).\n")
        f.write("# perturbation per case: " + "; ".join(f"{r[0]}: {r[7]}" for r in rows) + "\n")
        f.write("id,group,vehicle,cycle,payload_fraction,measured_co2_g_per_km,measured_series\n")
        for r in rows:
            f.write(",".join(str(x) for x in r[:7]) + "\n")
    print(f"wrote {OUT / 'cases.csv'} and {sum(1 for c in CASES if c[5])} series files")


if __name__ == "__main__":
    main()
