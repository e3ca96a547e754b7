"""Following a time trace by distance (model option trace_follow=distance) and VECTO's shift
strategy on VECTO's own traces (configuration 2 of hes vecto compare)."""
import numpy as np
import pytest

import hes
from hes.vecto import compare

from conftest import REPO

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
RESULTS_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"
PAPER_RR = {"rolling_resistance": "paper"}  # the default vehicle has no per-axle data
needs_reference = pytest.mark.skipif(not JOB_40T.exists(), reason=f"VECTO reference data not found at {VECTO}")


def _sprint_trace():
    """0.5 s samples: rest 2 s, 0 -> 40 km/h at 5 m/s2 (beyond any truck's power), 120 s at
    40 km/h, braking to rest at 1 m/s2, then a 40 s stop."""
    t, v = [0.0, 0.5, 1.0, 1.5, 2.0], [0.0] * 5
    while v[-1] < 100 / 9:
        t.append(t[-1] + 0.5), v.append(min(100 / 9, v[-1] + 2.5))
    for _ in range(240):
        t.append(t[-1] + 0.5), v.append(100 / 9)
    while v[-1] > 0:
        t.append(t[-1] + 0.5), v.append(max(0.0, v[-1] - 0.5))
    for _ in range(80):
        t.append(t[-1] + 0.5), v.append(0.0)
    return {"time_s": np.array(t), "speed_kmh": 3.6 * np.array(v), "grade_percent": np.zeros(len(t))}


def _trace_km(cycle):
    v = cycle["speed_kmh"] / 3.6
    return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(cycle["time_s"]))) / 1000


@pytest.mark.parametrize("shift_strategy", ["vecto"])
def test_by_distance_a_vehicle_behind_the_trace_still_drives_its_whole_road(shift_strategy):
    # The truck cannot accelerate at 2.5 m/s2: it falls behind. By time it then cruises at the
    # trace's speed that many metres behind and stops with the trace, short by the lag; by
    # distance it cruises the same, brakes where the trace braked and stands less: its distance
    # is the trace's to within the last braking step, and it stands still when the trace does.
    cycle = _sprint_trace()
    trace_km = _trace_km(cycle)
    by_time = hes.simulate(cycle=cycle, model="vecto", shift_strategy=shift_strategy, model_options=PAPER_RR)
    by_distance = hes.simulate(cycle=cycle, model="vecto", shift_strategy=shift_strategy,
                               model_options={**PAPER_RR, "trace_follow": "distance"})
    assert by_distance.document["options"]["model"]["trace_follow"] == "distance"
    assert by_time.document["options"]["model"]["trace_follow"] == "time"
    lag_km = trace_km - by_time.summary["distance_km"]
    assert lag_km > 0.010  # more than 10 m behind at the end by time
    assert abs(by_distance.summary["distance_km"] - trace_km) < 0.001  # within a metre by distance
    steps = by_distance.steps
    assert steps["speed_kmh"].iloc[-20:].max() == 0  # at rest through the end of the stop
    assert steps["speed_kmh"].max() <= cycle["speed_kmh"].max() + 1e-9  # never faster than the trace


def test_by_distance_is_by_time_where_the_vehicle_keeps_to_the_trace():
    # The default cycle is one the default truck follows: both modes give the same steps, bit for bit.
    a = hes.simulate(model="vecto", model_options=PAPER_RR)
    b = hes.simulate(model="vecto", model_options={**PAPER_RR, "trace_follow": "distance"})
    assert a.summary["reduced_speed"]["steps"] == 0
    assert np.array_equal(a.steps.to_numpy(), b.steps.to_numpy())


def test_bad_trace_follow_names_the_option():
    with pytest.raises(hes.InputError) as e:
        hes.simulate(model_options={"trace_follow": "position"})
    assert e.value.field.endswith("trace_follow")


def test_split_rest_steps_keeps_the_trace():
    cycle = compare.cycle_from_vmod(
        __import__("pandas").DataFrame({"time [s]": [0.25, 30.5, 60.75, 61.25], "dt [s]": [0.5, 60, 0.5, 0.5],
                                        "v_act [km/h]": [0, 0, 0, 1.8], "acc [m/s^2]": [0, 0, 0, 2],
                                        "grad [%]": [1, 1, 1, 2], "Gear [-]": [0, 0, 0, 1]}))
    split = compare.split_rest_steps(cycle)
    assert len(split["time_s"]) == len(cycle["time_s"]) + 119  # 60 s at rest in 120 pieces
    assert np.max(np.diff(split["time_s"])[:-1]) <= compare.REST_STEP_S + 1e-12
    assert split["time_s"][-1] == cycle["time_s"][-1] and split["road_distance_m"][-1] == cycle["road_distance_m"][-1]
    assert list(split["gear"][-3:]) == [0, 1, 1]


@pytest.fixture(scope="module")
def vecto_strategy_301():
    if not JOB_40T.exists():
        pytest.skip(f"VECTO reference data not found at {VECTO}")
    return compare.compare(JOB_40T, RESULTS_301, DECLARATION, ["vecto_vecto_shifts", "vecto_own_shifts"])


@needs_reference
def test_vecto_strategy_on_vectos_traces_takes_vectos_first_shifts(vecto_strategy_301):
    # Regional Delivery reference load: VECTO drives off in 4th, shifts 4-5-7-8-9-10 by 26 s, each
    # shift a 1 s roll in its trace. Judged on those rolls (low torque) the up loop skipped gears
    # (5 -> 8 at 9.6 s); judged on the wish around the roll, the same sequence at the same steps.
    run = next(r for r in vecto_strategy_301.runs if (r.mission, r.loading) == ("RegionalDelivery", "reference"))
    ours = run.steps["vecto_vecto_shifts"]
    cycle = compare.split_rest_steps(compare.cycle_from_vmod(run.vmod))
    early = ours["time_s"].to_numpy() <= 34.0
    assert np.array_equal(ours["gear"].to_numpy()[early], np.asarray(cycle["gear"])[:early.sum()])


@needs_reference
def test_configuration_2_with_vectos_strategy_within_target(vecto_strategy_301):
    # Issue 8: mean absolute error <= 0.3 % on the 40 t against VECTO 3.0.1; distance within 0.5 %
    # of VECTO's (by distance the runs no longer lose the road our extra shifts cost).
    c = vecto_strategy_301
    assert c.mean_absolute_error_percent("vecto_vecto_shifts") <= 0.3
    assert c.mean_absolute_error_percent("vecto_own_shifts") <= 0.3
    for run in c.runs:
        assert abs(run.distance_difference_percent("vecto_vecto_shifts")) < 0.5, (run.mission, run.loading)
