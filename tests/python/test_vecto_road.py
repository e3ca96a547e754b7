"""The comparison's road and bookkeeping (python/hes/vecto/compare.py): grade by distance for a run
that falls behind VECTO's trace, g/km over our own distance, reduced speed beyond the trace's
rounding, warnings, excluded VECTO runs, near-zero energy terms."""
import json
import os

import numpy as np
import pandas as pd
import pytest

import hes
from hes.vecto import compare

from conftest import REPO

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
RESULTS_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"

FOOT_M, CREST_M, CLIMB_PERCENT = 300.0, 1300.0, 8.0


def road_percent(s: float) -> float:
    return CLIMB_PERCENT if FOOT_M <= s < CREST_M else 0.0


def vmod_frame(accel_mps2: float, top_kmh: float, seconds: int = 150, road=road_percent) -> pd.DataFrame:
    """A VECTO-like modal trace in 1 s steps: from rest at accel_mps2 up to top_kmh, then steady,
    on a road flat but for a climb from FOOT_M to CREST_M; each step's grade is the road's at the
    step's start, as VECTO writes it."""
    v, s, rows = 0.0, 0.0, []
    for k in range(seconds):
        v1 = min(top_kmh / 3.6, v + accel_mps2)
        rows.append({"time [s]": k + 0.5, "dt [s]": 1.0, "v_act [km/h]": 3.6 * (v + v1) / 2,
                     "acc [m/s^2]": v1 - v, "grad [%]": road(s), "Gear [-]": 0})
        s += (v + v1) / 2
        v = v1
    return pd.DataFrame(rows)


def vehicle():
    doc = json.loads(hes.default_vehicle_text())
    doc["vehicle"]["payload_fraction"] = 1.0
    return doc


def test_a_run_that_falls_behind_gets_the_grade_of_the_road_it_is_on():
    cycle = compare.cycle_from_vmod(vmod_frame(0.5, 80))  # 80 km/h up 8 %: more than a full truck can do
    run = compare.simulate_on_road(vehicle(), cycle, model_options={"impose_gears": False})
    assert run.converged and run.iterations > 1
    steps = run.result.steps
    end = steps["distance_m"].to_numpy()
    start = np.concatenate([[0.0], end[:-1]])
    assert np.max(cycle["road_distance_m"][:-1] - start) > 100  # it does fall behind
    used = steps["grade_percent"].to_numpy()
    # VECTO's road changes grade at the first trace step it wrote with the new grade
    grade = cycle["grade_percent"]
    foot = cycle["road_distance_m"][np.argmax(grade == CLIMB_PERCENT)]
    crest = cycle["road_distance_m"][len(grade) - 1 - np.argmax(grade[::-1] == CLIMB_PERCENT) + 1]
    assert FOOT_M <= foot < FOOT_M + 30 and CREST_M <= crest < CREST_M + 30
    # (the grades were taken at positions within POSITION_TOLERANCE_M of those driven)
    m = compare.POSITION_TOLERANCE_M
    flat = (end <= foot - m) | (start >= crest + m)
    climbing = (start >= foot + m) & (end <= crest - m)
    assert np.all(used[flat] == 0) and np.allclose(used[climbing], CLIMB_PERCENT, atol=1e-9)
    # After the trace (by time) has passed the crest, we are still climbing: the grade is ours.
    past_crest_by_time = cycle["road_distance_m"][:-1] >= crest
    assert np.count_nonzero(past_crest_by_time & climbing) >= 3
    # The steps across the foot and the crest get the part of the climb they drove.
    across = np.flatnonzero(~flat & ~climbing)
    assert 2 <= len(across) <= 4
    for k in across:
        climbed = max(0.0, min(end[k], crest) - max(start[k], foot)) * CLIMB_PERCENT
        assert used[k] == pytest.approx(climbed / (end[k] - start[k]), abs=2 * m * CLIMB_PERCENT / (end[k] - start[k]))


def test_a_run_that_follows_the_trace_keeps_vectos_grades_exactly():
    cycle = compare.cycle_from_vmod(vmod_frame(0.3, 60, road=lambda s: 1.0 if FOOT_M <= s < CREST_M else 0.0))
    run = compare.simulate_on_road(vehicle(), cycle, model_options={"impose_gears": False})
    assert run.iterations == 1 and run.position_residual_m < 1e-6
    assert np.array_equal(run.result.steps["grade_percent"].to_numpy(), cycle["grade_percent"][:-1])
    by_time = hes.simulate(vehicle(), {k: cycle[k] for k in ("time_s", "speed_kmh", "grade_percent")},
                           model_options={"impose_gears": False})
    assert run.result.summary["co2_g"] == by_time.summary["co2_g"]


def test_grade_over_distance_by_hand():
    # VECTO's road: 10 m at 2 %, a standing step (grade 3 written), 10 m at -4 %, 10 m flat;
    # altitude 0, 0.2, 0.2, -0.2, -0.2 m.
    cycle = {"road_distance_m": np.array([0.0, 10, 10, 20, 30]), "road_altitude_m": np.array([0.0, 0.2, 0.2, -0.2, -0.2]),
             "grade_percent": np.array([2.0, 3.0, -4.0, 0.0, 0.0])}
    got = compare.grade_over_distance(cycle, [0, 10, 5, 7], [10, 10, 15, 7])
    # on the trace's own steps: VECTO's grades; 5-15 m, half up 2 % and half down 4 %: -1 %;
    # standing at 7 m off the trace: the road ahead (2 %)
    assert got.tolist() == pytest.approx([2.0, 3.0, -1.0, 2.0])


def run_comparison(distance_km, reduced_s):
    r = compare.RunComparison("v", "LongHaul", "full", 40000, 1000.0, vecto_distance_km=100.0)
    for c in ("vecto_gears",):
        r.distance_km[c] = distance_km
        r.co2_g_per_km[c] = 1000.0
        r.reduced_speed_time_s[c] = reduced_s
        r.max_speed_deficit_kmh[c] = 1.0
        r.road_position_residual_m[c] = 0.0
    return r


def test_warnings_for_lost_distance_and_reduced_speed():
    assert run_comparison(99.95, 0.0).warnings() == []
    (w,) = run_comparison(99.8, 0.0).warnings()
    assert "99.800 km differs from VECTO's 100.000 km by -0.20 %" in w
    (w,) = run_comparison(100.0, 2.5).warnings()
    assert "2.5 s below VECTO's trace" in w
    assert compare.energy_difference(0.002, 0.0007) is None and compare.energy_difference(1.01, 1.0) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def comparison_301():
    if not RESULTS_301.exists():
        pytest.skip(f"VECTO 3.0.1 results not found at {RESULTS_301}")
    return compare.compare(JOB_40T, RESULTS_301, DECLARATION)


def test_g_per_km_over_our_own_distance(comparison_301):
    for r in comparison_301.runs:
        for c in r.co2_g_per_km:
            assert r.co2_g_per_km[c] * r.distance_km[c] == pytest.approx(r.co2_g[c], rel=1e-12)
            assert r.co2_g_per_vecto_km[c] * r.vecto_distance_km == pytest.approx(r.co2_g[c], rel=1e-12)
    # Long Haul reference with our shifts fell 20 m behind the trace before the full-load fallback
    # fix (issue 8 cause 2, the hunt between two gears); now it keeps within 10 m of it, and its
    # g/km over its own (still shorter) distance stays above the per-VECTO-km figure.
    r = next(r for r in comparison_301.runs if (r.mission, r.loading) == ("LongHaul", "reference"))
    assert abs(r.distance_km["vecto_own_shifts"] - r.vecto_trace_distance_km) < 0.01
    assert r.co2_g_per_km["vecto_own_shifts"] > r.co2_g_per_vecto_km["vecto_own_shifts"]
    assert any("LongHaul reference, vecto_own_shifts" in w and "below VECTO's trace" in w for w in comparison_301.warnings())


def test_reduced_speed_beyond_the_traces_rounding(comparison_301):
    r = next(r for r in comparison_301.runs if (r.mission, r.loading) == ("LongHaul", "full"))
    steps = r.steps["vecto_own_shifts"]
    deficit = steps["target_speed_kmh"] - steps["speed_kmh"]
    assert r.reduced_speed_steps["vecto_own_shifts"] == int((deficit > compare.REDUCED_SPEED_TOLERANCE_KMH).sum())
    # the core flags every deficit above 1e-6 m/s; most of those are rounding-level
    assert r.core_reduced_speed_steps["vecto_own_shifts"] > 4 * r.reduced_speed_steps["vecto_own_shifts"]
    # configuration 3 keeps VECTO's trace: no reduced speed at all
    assert all(x.reduced_speed_steps["vecto_gears"] == 0 for x in comparison_301.runs)


def test_near_zero_energy_terms_are_not_percentages(comparison_301):
    table = comparison_301.table()
    eacc = [line for line in table.splitlines() if line.startswith("| Eacc |")]
    assert len(eacc) == 6 and all("n/a (< 0.05 kWh)" in line for line in eacc)
    doc = comparison_301.to_dict()
    assert doc["runs"][0]["energy_difference_percent"]["vecto_gears"]["Eacc [kWh]"] is None
    assert abs(doc["runs"][0]["energy_difference_percent"]["vecto_gears"]["Eair [kWh]"]) < 1
    assert "distance [km] and reduced-speed time" in table


def test_aborted_and_empty_vecto_runs_are_listed_as_excluded(tmp_path):
    if not RESULTS_301.exists():
        pytest.skip(f"VECTO 3.0.1 results not found at {RESULTS_301}")
    for vmod in RESULTS_301.glob("*.vmod"):
        os.symlink(vmod, tmp_path / vmod.name)  # read in place, not copied
    vsum = next(RESULTS_301.glob("*.vsum"))
    lines = vsum.read_text(encoding="utf-8-sig").splitlines()
    header = lines[0].split(",")
    status, co2 = header.index("Status"), header.index("CO2 [g/km]")
    for i, mutate in ((4, (status, "Aborted")), (5, (co2, ""))):  # rows 0-3 and 0-4
        cells = lines[i].split(",")
        cells[mutate[0]] = mutate[1]
        lines[i] = ",".join(cells)
    (tmp_path / vsum.name).write_text("\n".join(lines) + "\n", encoding="utf-8")
    c = compare.compare(JOB_40T, tmp_path, DECLARATION, configurations=["vecto_gears"])
    assert len(c.runs) == 4
    assert [(e["job"], e["reason"]) for e in c.excluded] == [("0-3", "VECTO status 'Aborted'"),
                                                             ("0-4", "no CO2 [g/km] result (got an empty cell)")]
    table = c.table()
    assert "EXCLUDED: VECTO run 0-3 (LongHaul.vdri, 0.0 kg loading): VECTO status 'Aborted'" in table
    assert c.to_dict()["excluded"][1]["reason"].startswith("no CO2")
