"""Fits the per-wheel inertia formula of the vehicle loader (cpp/src/vehicle_json.cpp,
docs/vehicle-format.md) to VECTO's declaration wheel table, read from the shared reference folder
(never copied into the repository):

    I_wheel = a * (D / 1 m)^b      D: tyre diameter (2 x free radius), I in kg m2

by least squares on log I over every row of Wheels.csv, and prints a, b and the residuals.

    python tools/fit_wheel_inertia.py [PATH/TO/Wheels.csv]   (default ../shared/reference/vecto/declaration/Wheels.csv)
"""
import csv
import math
import pathlib
import sys

import numpy as np

path = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else
                    pathlib.Path(__file__).resolve().parents[1] / ".." / "shared" / "reference" / "vecto" / "declaration" / "Wheels.csv")
with open(path, encoding="utf-8-sig") as f:
    rows = [r for r in csv.DictReader(f) if r.get("Wheel")]
d = np.array([float(r["d"]) / 1000 for r in rows])
inertia = np.array([float(r["Inertia"]) for r in rows])
b, log_a = np.polyfit(np.log(d), np.log(inertia), 1)
a = math.exp(log_a)
fit = a * d ** b
rel = fit / inertia - 1
print(f"{len(rows)} wheels from {path}")
print(f"I_wheel = {a:.3f} * D^{b:.3f}   (D in m, I in kg m2)")
print(f"relative residual: rms {np.sqrt(np.mean(rel ** 2)) * 100:.1f} %, max |.| {np.max(np.abs(rel)) * 100:.1f} % "
      f"({rows[int(np.argmax(np.abs(rel)))]['Wheel']}), median |.| {np.median(np.abs(rel)) * 100:.1f} %")
for name, dd, ii, ff in sorted(zip([r["Wheel"] for r in rows], d, inertia, fit), key=lambda x: x[1]):
    print(f"  {name:<14} D {dd * 1000:7.1f} mm  table {ii:5.1f}  formula {ff:5.1f}  {100 * (ff / ii - 1):+6.1f} %")
