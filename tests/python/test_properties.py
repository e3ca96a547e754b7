"""Property-based tests (hypothesis) over generated valid vehicles and cycles: finite outputs, a closed
energy ledger, determinism (the same bits twice; Python and hes_cli give the same files), monotonicity
(more payload or CdA never lowers the fuel of a fixed-gear constant-speed run) and the full-load
record (an engine torque above the full-load curve is never silent).

The examples are derandomized (the same on every run) and few, so the suite takes seconds; the
generators cover the ranges of real heavy-duty vehicles, not only the test truck."""
import copy
import json
import math
import subprocess

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import hes
from conftest import DATA

BASE = json.loads((DATA / "small_vehicle.json").read_text())
SETTINGS = dict(derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@st.composite
def vehicles(draw):
    """A valid vehicle: the test truck with its masses, road loads, tyre, final drive, auxiliaries
    and engine torque scaled over the range of rigid trucks and tractors."""
    v = copy.deepcopy(BASE)
    veh = v["vehicle"]
    veh["curb_mass_kg"] = draw(st.floats(3000, 30000))
    veh["max_payload_kg"] = draw(st.floats(500, 25000))
    veh["payload_fraction"] = draw(st.floats(0, 1))
    veh["cda_m2"] = draw(st.floats(2.0, 10.0))
    veh["rolling_resistance_coefficient"] = draw(st.floats(0.003, 0.012))
    veh["tyre_dynamic_radius_m"] = draw(st.floats(0.35, 0.55))
    v["final_drive"]["ratio"] = draw(st.floats(2.5, 6.0))
    v["auxiliaries"]["power_w"] = draw(st.floats(0, 8000))
    k = draw(st.floats(0.7, 2.5))  # a bigger or smaller engine of the same shape
    flc = v["engine"]["full_load_curve"]
    flc["full_load_torque_nm"] = [t * k for t in flc["full_load_torque_nm"]]
    fm = v["engine"]["fuel_map"]
    fm["torque_nm"] = [t * k if t > 0 else t * max(k, 1) for t in fm["torque_nm"]]
    fm["fuel_g_per_h"] = [f * k for f in fm["fuel_g_per_h"]]
    return v


@st.composite
def cycles(draw, max_segments=6):
    """A valid time cycle at 1 Hz: from standstill through segments of cruise at drawn speeds and
    grades, joined by ramps of at most 1 m/s2, back to standstill; with or without phases."""
    segments = draw(st.lists(st.tuples(st.integers(5, 60), st.floats(0, 90), st.floats(-6, 6)),
                             min_size=1, max_size=max_segments))
    speed, grade, phase = [0.0], [0.0], ["urban"]
    names = ("urban", "rural", "motorway")
    for i, (duration, target, g) in enumerate(segments + [(3, 0.0, 0.0)]):
        while abs(speed[-1] - target) > 1e-9 or duration > 0:
            step = max(-3.6, min(3.6, target - speed[-1]))
            speed.append(speed[-1] + step)
            grade.append(g)
            phase.append(names[min(i * 3 // len(segments), 2)])
            if abs(step) < 1e-9:
                duration -= 1
    n = len(speed)
    cycle = {"time_s": np.arange(n, dtype=float), "speed_kmh": np.round(speed, 6), "grade_percent": np.array(grade)}
    if draw(st.booleans()):
        cycle["phase"] = phase
    return cycle


def _numbers(doc, where=""):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _numbers(v, f"{where}.{k}")
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        yield where, doc


@settings(max_examples=60, **SETTINGS)
@given(vehicles(), cycles())
def test_outputs_are_finite_and_the_ledger_closes(vehicle, cycle):
    r = hes.simulate(vehicle, cycle)
    for where, x in _numbers({"summary": r.summary, "phases": r.phases, "vehicle": r.document["vehicle"]}):
        assert math.isfinite(x), where
    floats = r.steps.select_dtypes("float64").to_numpy()
    assert np.isfinite(floats).all()
    for s in [r.summary, *r.phases.values()]:
        e = s["energy_kwh"]
        terms = sum(v for k, v in e.items() if k not in ("engine", "engine_positive", "engine_negative", "ledger_residual"))
        # The ledger terms sum to the engine's crankshaft energy, to round-off (paper eq. 24).
        assert abs(terms - e["engine"]) <= 1e-9 * (e["engine_positive"] + abs(e["engine_negative"]) + 1e-3)
        assert abs(e["ledger_residual"]) <= 1e-9 * (e["engine_positive"] + abs(e["engine_negative"]) + 1e-3)
    assert r.summary["fuel_g"] >= 0 and r.summary["distance_km"] >= 0


@settings(max_examples=10, **SETTINGS)
@given(vehicles(), cycles())
def test_same_inputs_give_the_same_bits(vehicle, cycle):
    a, b = hes.simulate(vehicle, cycle), hes.simulate(vehicle, cycle)
    assert json.dumps(a.document) == json.dumps(b.document)
    assert a.steps.select_dtypes("float64").to_numpy().tobytes() == b.steps.select_dtypes("float64").to_numpy().tobytes()


def _csv(cycle) -> str:
    cols = [c for c in ("time_s", "speed_kmh", "grade_percent", "phase") if c in cycle]
    rows = zip(*[[repr(float(x)) if c != "phase" else x for x in cycle[c]] for c in cols])
    return ",".join(cols) + "\n" + "".join(",".join(r) + "\n" for r in rows)


@settings(max_examples=8, **SETTINGS)
@given(vehicle=vehicles(), cycle=cycles(max_segments=3))
def test_python_and_hes_cli_write_identical_files(tmp_path_factory, hes_cli_command, vehicle, cycle):
    d = tmp_path_factory.mktemp("same")
    (d / "v.json").write_text(json.dumps(vehicle))
    (d / "c.csv").write_text(_csv(cycle))
    hes.simulate(str(d / "v.json"), str(d / "c.csv")).write(d / "py")
    p = subprocess.run([hes_cli_command, "run", str(d / "v.json"), "--cycle", str(d / "c.csv"), "--quiet",
                        "--out", str(d / "cli")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    for name in ("summary.json", "steps.csv"):
        assert (d / "py" / name).read_bytes() == (d / "cli" / name).read_bytes(), name


def _constant_speed(speed_kmh, gear, grade, seconds=60):
    n = seconds + 1
    return {"time_s": np.arange(n, dtype=float), "speed_kmh": np.full(n, speed_kmh),
            "grade_percent": np.full(n, grade), "gear": np.full(n, float(gear))}


@settings(max_examples=50, **SETTINGS)
@given(vehicles(), st.floats(20, 85), st.integers(3, 6), st.floats(0, 4), st.floats(-4, 4), st.floats(0, 1),
       st.floats(0, 1), st.floats(1.0, 1.5))
def test_more_payload_or_cda_never_lowers_fuel_at_fixed_gear_and_constant_speed(vehicle, v, gear, grade, any_grade, p1,
                                                                                 p2, cda_factor):
    # Payload on a level or rising road: the mass-dependent force m g (f_r cos a + sin a) is then
    # positive. Downhill steeper than -f_r it is negative and a heavier truck rightly needs less
    # power (hypothesis found exactly that at -1 %: 10.63 g for 3500 kg, 10.69 g for 3000 kg).
    cycle = _constant_speed(v, gear, grade)
    lo, hi = min(p1, p2), max(p1, p2)
    fuel = [hes.simulate(vehicle, cycle, payload_fraction=p, record_steps=False).summary["fuel_g"] for p in (lo, hi)]
    assert fuel[1] >= fuel[0]
    # Air drag does not depend on the grade: more CdA never lowers the fuel, up or down.
    cycle = _constant_speed(v, gear, any_grade)
    heavier_drag = copy.deepcopy(vehicle)
    heavier_drag["vehicle"]["cda_m2"] *= cda_factor
    base = hes.simulate(vehicle, cycle, record_steps=False).summary["fuel_g"]
    assert hes.simulate(heavier_drag, cycle, record_steps=False).summary["fuel_g"] >= base


@settings(max_examples=40, **SETTINGS)
@given(vehicles(), st.floats(20, 85), st.integers(1, 6), st.floats(0, 8), st.booleans())
def test_full_load_is_never_exceeded_silently(vehicle, v, gear, grade, impose):
    cycle = _constant_speed(v, gear, grade, seconds=30)
    if not impose:
        del cycle["gear"]
    r = hes.simulate(vehicle, cycle)
    s = r.steps
    over = int((s["engine_torque_nm"] > s["full_load_torque_nm"] * (1 + 1e-9) + 1e-9).sum())
    if over:
        assert r.summary["full_load_exceeded_steps"] == over
        if "warnings" in r.document:  # summary.json's warnings list (one line per suspicious condition)
            assert r.document["warnings"], r.document
    if not impose:  # the shift strategy picks a gear the engine can hold, slowing down instead
        assert over == 0
