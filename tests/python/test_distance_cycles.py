"""Distance-based cycles (.vdri) with VECTO's driver and with the trace driver, from every front
end: hes.load_cycle, hes.simulate, PreparedVehicle.simulate, hes.vecto.mission_cycle, hes run."""
import json
import pathlib
import subprocess

import numpy as np
import pytest

import hes
import hes.vecto
from conftest import REPO, assert_one_line_error

SHARED = REPO.parent / "shared" / "reference" / "vecto"
# 5 s stop, 2 km at 60 km/h with a 2 % climb from 800 m, 30 km/h from 1500 m, 3 s stop at the end.
VDRI = "<s>,<v>,<grad>,<stop>\n0,0,0,5\n1,60,0,0\n800,60,2,0\n1500,30,0,0\n2000,0,0,3\n"


@pytest.fixture()
def vdri(tmp_path):
    path = tmp_path / "short.vdri"
    path.write_text(VDRI)
    return path


def _accelerations(steps):
    v = steps["speed_kmh"].to_numpy() / 3.6
    v0 = np.concatenate([[0.0], v[:-1]])
    return v0, (v - v0) / steps["step_duration_s"].to_numpy()


def test_load_cycle_reads_a_vdri(vdri):
    cycle, record = hes.load_cycle(vdri)
    assert cycle.distance_based and cycle.length_m == 2000
    assert record[0] == "cycle" and record[1] == str(vdri)
    rows = cycle.rows
    assert rows["distance_m"] == [0, 1, 800, 1500, 2000]
    assert rows["speed_kmh"][0] == pytest.approx(60)  # the stop row drives off towards the next target
    assert rows["approach_kmh"][0] == 0
    assert rows["altitude_m"][3] == pytest.approx(14.0)  # 700 m at 2 %
    assert hes.vecto.mission_cycle(vdri).length_m == 2000


def test_vecto_driver_is_the_default_on_a_distance_cycle(vdri):
    r = hes.simulate(cycle=vdri)
    assert r.document["options"]["model"]["driver"] == "vecto"
    assert r.summary["distance_km"] == pytest.approx(2.0, abs=1e-12)
    steps = r.steps
    # Both stops, as VECTO runs them: 0.5 + (stop - 1) + 0.5 s.
    standing = steps[(steps["speed_kmh"] == 0) & (steps["distance_m"].diff().fillna(0) == 0)]
    assert standing["step_duration_s"].tolist() == [0.5, 4.0, 0.5, 0.5, 2.0, 0.5]
    # The lower target from 1500 m is reached there, not later.
    at = steps[np.isclose(steps["distance_m"], 1500)]
    assert len(at) == 1 and at["speed_kmh"].iloc[0] <= 30 + 1e-6
    v0, a = _accelerations(steps)
    limits = hes._core.declaration_truck_acceleration()
    assert all(a <= np.array([limits.acc(v) for v in v0]) + 1e-9)
    assert abs(r.summary["energy_kwh"]["ledger_residual"]) < 1e-9
    # The motion checks measure a distance cycle by its length (it has no time trace): a run that
    # drives it to its end has nothing to warn about.
    assert r.warnings == []


def test_acceleration_limits_from_a_dict_and_a_vacc(vdri, tmp_path):
    slow = {"speed_kmh": [0, 100], "acc_mps2": [0.3, 0.3], "dec_mps2": [-0.5, -0.5]}
    r = hes.simulate(cycle=vdri, acceleration_limits=slow)
    _, a = _accelerations(r.steps)
    assert a.max() <= 0.3 + 1e-9
    assert r.summary["duration_s"] > hes.simulate(cycle=vdri).summary["duration_s"]
    vacc = tmp_path / "slow.vacc"
    vacc.write_text("v [km/h],acc [m/s2],dec [m/s2]\n0,0.3,-0.5\n100,0.3,-0.5\n")
    again = hes.simulate(cycle=vdri, acceleration_limits=vacc)
    assert again.summary["co2_g_per_km"] == r.summary["co2_g_per_km"]
    assert {"role": "acceleration_limits", "source": str(vacc)}.items() <= again.document["inputs"][-1].items()


def test_trace_driver_follows_the_time_trace_of_the_cycle(vdri):
    r = hes.simulate(cycle=vdri, driver="trace")
    assert r.document["options"]["model"]["driver"] == "trace"
    assert r.summary["distance_km"] == pytest.approx(2.0, abs=1e-9)
    trace = hes._core.time_trace(hes.load_cycle(vdri)[0])
    assert r.summary["steps"] == trace.steps


def test_prepared_vehicle_takes_the_driver_per_run(vdri):
    p = hes.prepare()
    assert p.simulate(vdri).document["options"]["model"]["driver"] == "vecto"
    assert p.simulate(vdri, driver="trace").document["options"]["model"]["driver"] == "trace"
    assert p.simulate(vdri).summary == hes.simulate(cycle=vdri).summary


@pytest.mark.parametrize("text, field", [
    ("<s>,<v>,<grad>,<stop>,<foo>\n0,0,0,1,0\n10,10,0,0,0\n", "bad.vdri.foo"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,1\n10,x,0,0\n", "bad.vdri.v"),
    ("<s>,<v>,<grad>,<stop>\n0,10,0,1\n10,10,0,0\n", "bad.vdri.stop"),
])
def test_bad_vdri_is_one_line_naming_file_and_column(tmp_path, text, field):
    path = tmp_path / "bad.vdri"
    path.write_text(text)
    with pytest.raises(hes.InputError) as e:
        hes.load_cycle(path)
    assert e.value.field == str(tmp_path / field) and "\n" not in str(e.value)


def test_bad_driver_and_limits_are_input_errors(vdri):
    with pytest.raises(hes.InputError) as e:
        hes.simulate(driver="vecto")  # the demonstration cycle is time-based
    assert e.value.field == "model.driver"
    with pytest.raises(hes.InputError) as e:
        hes.simulate(cycle=vdri, driver="fast")
    assert e.value.field == "model.driver"
    with pytest.raises(hes.InputError) as e:
        hes.simulate(acceleration_limits={"speed_kmh": [0, 100], "acc_mps2": [1, 1], "dec_mps2": [-1, -1]})
    assert e.value.field == "acceleration_limits"
    with pytest.raises(hes.InputError) as e:
        hes.simulate(cycle=vdri, acceleration_limits={"speed_kmh": [0, 100], "acc_mps2": [1, -1], "dec_mps2": [-1, -1]})
    assert e.value.field == "acceleration_limits.acc"
    with pytest.raises(hes.InputError) as e:
        hes.simulate(cycle=vdri, acceleration_limits={"speed_kmh": [0, 100]})
    assert e.value.field == "acceleration_limits.acc_mps2"


def _run(command, *args):
    return subprocess.run([command, *map(str, args)], capture_output=True, text=True, timeout=120)


def test_hes_run_on_a_vdri(tmp_path, vdri, hes_command):
    vacc = tmp_path / "a.vacc"
    vacc.write_text("v,acc,dec\n0,0.8,-1\n120,0.4,-0.5\n")
    done = _run(hes_command, "run", "--cycle", vdri, "--driver", "trace", "--acceleration-limits", vacc, "--out", tmp_path / "o",
                "--quiet")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["options"]["model"]["driver"] == "trace"
    assert summary["inputs"][-1]["role"] == "acceleration_limits"
    bad = tmp_path / "bad.vacc"
    bad.write_text("v,acc,dec\n0,0.8,1\n120,0.4,-0.5\n")
    assert_one_line_error(_run(hes_command, "run", "--cycle", vdri, "--acceleration-limits", bad), bad, "dec")


@pytest.mark.skipif(not (SHARED / "declaration" / "MissionCycles").is_dir(), reason="VECTO reference data not in ../shared")
def test_long_haul_mission_with_the_imported_40t():
    from hes.vecto import files, importer

    job = SHARED / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
    run = next(r for r in importer.load_job(job, SHARED / "declaration") if r.name == "LongHaul_reference")
    r = hes.simulate(run.vehicle, hes.vecto.mission_cycle(run.cycle_path), model="vecto",
                     whtc_weights_outside_phases=run.whtc_weights)
    vsum = files.read_vsum(SHARED / "40t-long-haul-truck" / "results-vecto-3.0.1" / "40t_Long_Haul_Truck.vsum")
    row = next(x for x in vsum if x["Cycle [-]"] == "LongHaul.vdri" and x["Loading [kg]"] == 19300)
    # The cycle's distance exactly; the driving time within 2 % of VECTO's (its own shift
    # strategy with traction interruptions is not used here).
    assert r.summary["distance_km"] == pytest.approx(row["distance [km]"], rel=1e-9)
    assert r.summary["duration_s"] == pytest.approx(row["time [s]"], rel=0.02)
