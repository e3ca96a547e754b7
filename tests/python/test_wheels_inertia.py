"""Wheel inertia defaulted from the tyre when a vehicle file omits it: recorded in summary.json's
vehicle section (only then), and the formula's constants are the fit to VECTO's declaration wheel
table (read from ../shared, skipped where absent)."""
import json
import math
import pathlib
import re
import subprocess
import sys

import pytest

import hes

REPO = pathlib.Path(__file__).resolve().parents[2]
WHEELS = REPO / ".." / "shared" / "reference" / "vecto" / "declaration" / "Wheels.csv"


def test_derived_inertia_is_recorded_and_given_inertia_is_not():
    v = json.loads(hes.default_vehicle_text())
    given = hes.simulate(v, record_steps=False)
    assert "wheels_inertia_source" not in given.document["vehicle"]
    del v["vehicle"]["wheels_inertia_kgm2"]
    derived = hes.simulate(v, record_steps=False)
    d = 2 * v["vehicle"]["tyre_free_radius_m"]
    assert derived.document["vehicle"]["wheels_inertia_kgm2"] == pytest.approx(6 * 12.38 * d ** 4.068, rel=1e-12)
    assert derived.document["vehicle"]["wheels_inertia_kgm2"] == pytest.approx(29.51, abs=0.01)
    assert "derived from the tyre" in derived.document["vehicle"]["wheels_inertia_source"]
    # 29.5 instead of the file's 27.0 kg m2: the wheel-inertia energy term changes, CO2 by under 0.1 %.
    assert derived.summary["co2_g_per_km"] == pytest.approx(given.summary["co2_g_per_km"], rel=1e-3)
    assert derived.summary["co2_g_per_km"] != given.summary["co2_g_per_km"]
    assert hes.load_vehicle(v)[0].wheels_inertia_kgm2 == pytest.approx(6 * 12.38 * d ** 4.068)


@pytest.mark.skipif(not WHEELS.exists(), reason="VECTO declaration Wheels.csv not in ../shared/reference/vecto/declaration")
def test_formula_constants_are_the_fit_to_vectos_wheel_table():
    out = subprocess.run([sys.executable, str(REPO / "tools" / "fit_wheel_inertia.py"), str(WHEELS)],
                         capture_output=True, text=True, check=True).stdout
    a, b = map(float, re.search(r"I_wheel = ([0-9.]+) \* D\^([0-9.]+)", out).groups())
    header = (REPO / "cpp" / "include" / "hes" / "vehicle.hpp").read_text()
    ca = float(re.search(r"kWheelInertiaFitA = ([0-9.]+);", header).group(1))
    cb = float(re.search(r"kWheelInertiaFitB = ([0-9.]+);", header).group(1))
    assert math.isclose(a, ca, abs_tol=0.005) and math.isclose(b, cb, abs_tol=0.0005), (a, b, ca, cb)
    rms = float(re.search(r"rms ([0-9.]+) %", out).group(1))
    assert rms < 20  # the documented residual (17.1 %)
