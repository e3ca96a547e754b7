"""VECTO's shift strategy from the front ends: the model option shift_strategy (Python keyword,
both command lines, recorded in summary.json), the gearbox fields it reads, and the importer
filling them from the .vgbx (and a .vgbs polygon). The strategy's physics is tested in C++
(tests/cpp/test_vecto_shift.cpp)."""
import json
import shutil
import subprocess

import pytest

import hes
from hes.vecto import load_job

from conftest import REPO

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
JOB_12T = VECTO / "12t-delivery-truck" / "12t Delivery Truck.vecto"
needs_reference = pytest.mark.skipif(not JOB_40T.exists(), reason=f"VECTO reference data not found at {VECTO}")


def test_the_option_is_recorded_and_changes_the_run():
    hes_rules = hes.simulate(record_steps=True)
    vecto = hes.simulate(shift_strategy="vecto", record_steps=True)
    assert hes_rules.document["options"]["model"]["shift_strategy"] == "hes"
    assert vecto.document["options"]["model"]["shift_strategy"] == "vecto"
    # The paper's mean-speed scheme: the interruptions are gear-0 steps while moving.
    moving_neutral = ((vecto.steps["gear"] == 0) & (vecto.steps["speed_kmh"] > 0)).sum()
    assert moving_neutral > 0
    assert ((hes_rules.steps["gear"] == 0) & (hes_rules.steps["speed_kmh"] > 0)).sum() == 0
    assert abs(vecto.summary["energy_kwh"]["ledger_residual"]) < 1e-9
    with pytest.raises(hes.InputError) as e:
        hes.simulate(shift_strategy="polygons")
    assert e.value.field == "model.shift_strategy"


def test_prepared_vehicle_takes_the_strategy_per_run():
    p = hes.prepare()
    a = p.simulate(shift_strategy="vecto", record_steps=False)
    b = hes.prepare(model_options={"shift_strategy": "vecto"}).simulate(record_steps=False)
    assert a.summary == b.summary
    assert p.simulate(record_steps=False).summary == hes.simulate(record_steps=False).summary
    assert p.model_options["shift_strategy"] == "hes"  # the prepared vehicle itself is unchanged


def test_both_command_lines_take_shift_strategy(tmp_path, hes_command, hes_cli_command):
    a, b = tmp_path / "python", tmp_path / "cpp"
    for command, out in ((hes_command, a), (hes_cli_command, b)):
        p = subprocess.run([command, "run", "--shift-strategy", "vecto", "--no-steps", "--quiet", "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()
    assert json.loads((a / "summary.json").read_text())["options"]["model"]["shift_strategy"] == "vecto"
    for command in (hes_command, hes_cli_command):
        p = subprocess.run([command, "run", "--shift-strategy", "fast"], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and "shift_strategy" in lines[0], p.stderr


def _vehicle_with_gearbox(**fields):
    doc = json.loads(hes._core.default_vehicle_json().decode())
    doc["gearbox"].update(fields)
    return doc


@pytest.mark.parametrize("fields, field, words", [
    ({"type": "cvt"}, "gearbox.type", "amt or mt"),
    ({"traction_interruption_s": 9.0}, "gearbox.traction_interruption_s", "must lie in"),
    ({"early_upshift": "yes"}, "gearbox.early_upshift", "true or false"),
])
def test_bad_gearbox_fields_name_the_field(fields, field, words):
    with pytest.raises(hes.InputError) as e:
        hes.simulate(_vehicle_with_gearbox(**fields))
    assert e.value.field == field and words in e.value.reason


def test_a_bad_shift_polygon_names_its_field():
    doc = _vehicle_with_gearbox()
    doc["gearbox"]["gears"][0]["shift_polygon"] = {"engine_torque_nm": [0, 1000], "downshift_rpm": [900, 900],
                                                   "upshift_rpm": [800, 1500]}
    with pytest.raises(hes.InputError) as e:
        hes.simulate(doc)
    assert e.value.field == "gearbox.gears[0].shift_polygon.downshift_rpm"


@needs_reference
def test_importer_fills_the_box_type_and_interruption():
    amt = load_job(JOB_40T, DECLARATION)[0].vehicle["gearbox"]
    mt = load_job(JOB_12T, DECLARATION)[0].vehicle["gearbox"]
    assert (amt["type"], amt["traction_interruption_s"], amt["early_upshift"]) == ("amt", 1.0, True)
    assert (mt["type"], mt["traction_interruption_s"], mt["early_upshift"]) == ("mt", 2.0, False)
    assert "shift_polygon" not in amt["gears"][0]  # declaration mode computes the polygons


@needs_reference
def test_importer_reads_a_given_shift_polygon_in_engineering_mode(tmp_path):
    job = tmp_path / "job"
    shutil.copytree(JOB_40T.parent, job, ignore=shutil.ignore_patterns("results-*"))
    gbx_path = job / "40t_Long_Haul_Truck.vgbx"
    gbx = json.loads(gbx_path.read_text(encoding="utf-8-sig"))
    gbx["Body"]["SavedInDeclMode"] = False
    gbx["Body"]["TracInt"] = 1.5
    gbx["Body"]["Gears"][3]["ShiftPolygon"] = "gear3.vgbs"
    gbx_path.write_text(json.dumps(gbx))
    (job / "gear3.vgbs").write_text("engine torque [Nm],downshift rpm [1/min],upshift rpm [1/min]\n"
                                    "-200,600,1200\n1000,700,1300\n2500,1100,1800\n")
    gearbox = load_job(job / JOB_40T.name, DECLARATION)[0].vehicle["gearbox"]
    assert gearbox["traction_interruption_s"] == 1.5
    assert gearbox["gears"][2]["shift_polygon"] == {"engine_torque_nm": [-200.0, 1000.0, 2500.0],
                                                    "downshift_rpm": [600.0, 700.0, 1100.0],
                                                    "upshift_rpm": [1200.0, 1300.0, 1800.0]}
    assert "shift_polygon" not in gearbox["gears"][0]
    r = hes.simulate(load_job(job / JOB_40T.name, DECLARATION)[0].vehicle, shift_strategy="vecto", record_steps=False)
    assert r.summary["distance_km"] > 0
