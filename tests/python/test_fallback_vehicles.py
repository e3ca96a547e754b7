"""The full-load fallback and the HES shift rules on a vehicle other than the 40 t (issue 8): VECTO's
12 t delivery truck (6-speed manual box, 2 s traction interruption), each Long Haul run driven as
VECTO drives it with the HES rules (`hes vecto run`), then its own step table replayed as a time
trace (configuration 2, the HES rules, following by distance: tools/vecto_trace_selfcheck.py).
The same vehicle and rules on the trace of their own run must drive the trace's road and burn
what the run burned. Before the fallback's gear choice was fixed, the reference run's replay was
braked from 48 to 29 km/h into 2nd at the engine's maximum speed 24 s into the cycle and stayed
there for the rest of it (66.9 % of the road not driven, +74 % CO2 per km). Skips where the
shared reference data is absent."""
import sys

import numpy as np
import pytest

from conftest import REPO

sys.path.insert(0, str(REPO / "tools"))

VECTO = REPO.parent / "shared" / "reference" / "vecto"
JOB_12T = VECTO / "12t-delivery-truck" / "12t Delivery Truck.vecto"
DECLARATION = VECTO / "declaration"

pytestmark = pytest.mark.skipif(not JOB_12T.exists() or not DECLARATION.exists(),
                                reason=f"VECTO's 12 t job not found at {JOB_12T.parent}")


@pytest.fixture(scope="module")
def long_haul_hes():
    import hes.vecto
    return hes.vecto.run_job(JOB_12T, DECLARATION, missions=["LongHaul"], shift_strategy="hes")


@pytest.mark.parametrize("loading", ["empty", "reference", "full"])
def test_12t_replays_its_own_long_haul_run_with_the_hes_rules(long_haul_hes, loading):
    from hes.vecto import compare as C
    from vecto_trace_selfcheck import trace_frame

    done = long_haul_hes
    run = next(r for r in done.plan.runs if r.name == f"LongHaul_{loading}")
    steps = done.steps[run.name]
    cycle = C.split_rest_steps(C.cycle_from_vmod(trace_frame(steps), run.name))
    road = C.simulate_on_road(run.vehicle, cycle, whtc_weights_outside_phases=run.whtc_weights, model="vecto",
                              model_options={"impose_gears": False, "shift_strategy": "hes", "trace_follow": "distance"})
    s = road.result.summary
    st = road.result.steps
    trace_km = cycle["road_distance_m"][-1] / 1000
    # The trace's whole road is driven.
    assert s["distance_km"] == pytest.approx(trace_km, rel=1e-4)
    # The engine stays within its speed range (the run's own maximum is the full-load curve's end).
    max_rpm = max(run.vehicle["engine"]["full_load_curve"]["speed_rpm"])
    assert st["engine_speed_rpm"].max() <= max_rpm * (1 + 1e-9)
    # Below the trace's speed only where the run itself rode full load: seconds, not the cycle.
    low = (st["target_speed_kmh"] - st["speed_kmh"]).to_numpy() > 1.0
    assert st["step_duration_s"].to_numpy()[low].sum() < 60
    # The same CO2 per km as the run whose trace it is (the gear choices differ at some shifts).
    ref = float(done.summary.loc[done.summary["run"] == run.name, "co2_g_per_km"].iloc[0])
    assert s["co2_g"] / s["distance_km"] == pytest.approx(ref, rel=0.005)
    # The gear agrees with the run's nearly everywhere.
    assert C.gear_agreement_percent(st, cycle) > 95
