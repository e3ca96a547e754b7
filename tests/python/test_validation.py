"""hes.validate / hes validate: metrics by hand and from the paper's Table 5, a case that is its own
measurement, the synthetic demonstration, bad cases files."""
import json
import subprocess

import numpy as np
import pandas as pd
import pytest

from conftest import assert_one_line_error

import hes
from hes import validation

# The paper's Table 5 (measured, simulated CO2 in g/km), cases 1-1 .. 13.
TABLE_5 = [(374.0, 377.0), (359.6, 377.0), (398.1, 377.0), (482.5, 503.7), (507.2, 546.4), (568.1, 546.4),
           (779.1, 742.9), (723.0, 742.9), (597.0, 602.4), (594.0, 602.4), (593.7, 602.4), (504.7, 488.7),
           (646.2, 610.9), (895.5, 831.8), (947.8, 887.0), (920.3, 843.2), (788.5, 746.4), (833.6, 754.3),
           (799.5, 773.2)]


def test_metrics_by_hand():
    measured, simulated = [100.0, 200.0, 300.0], [110.0, 190.0, 300.0]
    np.testing.assert_allclose(validation.relative_errors_percent(measured, simulated), [10.0, -5.0, 0.0])
    assert validation.mean_absolute_error_percent(measured, simulated) == pytest.approx(5.0, rel=1e-15)
    # Deviations from the means: measured (-100, 0, 100), simulated (-90, -10, 100).
    assert validation.r_squared(measured, simulated) == pytest.approx(19000.0 ** 2 / (20000.0 * 18200.0), rel=1e-14)
    assert validation.r_squared_identity(measured, simulated) == pytest.approx(1 - 200.0 / 20000.0, rel=1e-14)
    assert validation.r_squared([100.0], [101.0]) is None
    assert validation.r_squared([100.0, 100.0], [99.0, 101.0]) is None


def test_metrics_reproduce_the_papers_table_5():
    measured, simulated = zip(*TABLE_5)
    assert validation.mean_absolute_error_percent(measured, simulated) == pytest.approx(4.6, abs=0.05)
    # The paper's R^2 is the squared correlation (0.9797 printed; 0.97965 from the rounded table) ...
    assert validation.r_squared(measured, simulated) == pytest.approx(0.9797, abs=1.5e-4)
    # ... not the R^2 about the 1:1 line, which the same numbers put at 0.954.
    assert validation.r_squared_identity(measured, simulated) == pytest.approx(0.9538, abs=1e-4)
    # Chassis dynamometer (cases 1-5, 11 tests) 3.5 %, real road (cases 6-13) 6.1 %.
    assert validation.mean_absolute_error_percent(measured[:11], simulated[:11]) == pytest.approx(3.5, abs=0.05)
    assert validation.mean_absolute_error_percent(measured[11:], simulated[11:]) == pytest.approx(6.1, abs=0.05)


def _write_series(path, steps, note="# test series\n"):
    with open(path, "w") as f:
        f.write(note + "time_s,engine_speed_rpm,engine_torque_nm\n")
        for t, n, m in zip(steps["time_s"], steps["engine_speed_rpm"], steps["engine_torque_nm"]):
            f.write(f"{t!r},{n!r},{m!r}\n")


def test_a_case_measured_by_its_own_simulation_has_no_error(repo, tmp_path):
    truck = str(repo / "vehicles" / "generic_medium_truck_6p3l.json")
    same = hes.simulate(truck, payload_fraction=0.3)
    _write_series(tmp_path / "same.csv", same.steps)
    heavier = hes.simulate(truck, payload_fraction=0.9, record_steps=False).summary["co2_g_per_km"]
    cases = {"note": "test cases", "cases": [
        {"id": "same", "vehicle": truck, "payload_fraction": 0.3, "measured_co2_g_per_km": same.summary["co2_g_per_km"],
         "measured_series": "same.csv", "group": "a"},
        {"id": "heavier", "vehicle": truck, "payload_fraction": 0.3, "measured_co2_g_per_km": heavier, "group": "b"},
        {"id": "broken", "vehicle": "missing.json", "measured_co2_g_per_km": 500},
    ]}
    (tmp_path / "cases.json").write_text(json.dumps(cases))
    v = hes.validate(str(tmp_path / "cases.json"), out=tmp_path / "report")
    t = v.table.set_index("id")
    assert t.loc["same", "relative_error_percent"] == 0.0
    assert t.loc["same", "engine_speed_rmse_rpm"] == 0.0 and t.loc["same", "engine_torque_rmse_nm"] == 0.0
    assert t.loc["same", "series_points"] == len(same.steps)
    expected = (same.summary["co2_g_per_km"] - heavier) / heavier * 100
    assert t.loc["heavier", "relative_error_percent"] == pytest.approx(expected, rel=1e-12) and expected < 0
    assert t.loc["broken", "status"] == "error" and "missing.json" in t.loc["broken", "error"]
    assert (v.cases_ok, v.cases_failed) == (2, 1)
    assert v.mae_percent == pytest.approx(abs(expected) / 2, rel=1e-12)
    assert v.groups == {"a": {"mae_percent": 0.0, "cases": 1}, "b": {"mae_percent": pytest.approx(abs(expected)), "cases": 1}}
    assert v.notes == ["test cases"]
    report = tmp_path / "report"
    for name in ("validation.md", "validation.json", "validation.csv", "correlation.png", "series_same.png"):
        assert (report / name).stat().st_size > 0, name
    doc = json.loads((report / "validation.json").read_text())
    assert doc["mae_percent"] == v.mae_percent and doc["r2"] == v.r2 and "r2" in doc["definitions"]
    assert "| same | a |" in (report / "validation.md").read_text()


def test_demonstration_cases_are_synthetic_and_consistent(repo, hes_command, tmp_path):
    cases = repo / "examples" / "validation" / "cases.csv"
    text = cases.read_text()
    assert text.startswith("# SYNTHETIC")
    done = subprocess.run([hes_command, "validate", str(cases), "--out", str(tmp_path / "v")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "SYNTHETIC" in done.stdout
    md = (tmp_path / "v" / "validation.md").read_text()
    assert "SYNTHETIC" in md
    table = pd.read_csv(tmp_path / "v" / "validation.csv").set_index("id")
    # The unperturbed case reproduces its "measurement" exactly (regenerate the demonstration
    # with tools/make_validation_demo.py if the model changed), series included.
    assert table.loc["S5-unperturbed", "relative_error_percent"] == 0.0
    assert table.loc["S5-unperturbed", "engine_torque_rmse_nm"] < 1e-3  # the series file has 4 decimals
    # More drag, rolling resistance or auxiliary power in the "measured" vehicle: the nominal
    # simulation comes out low.
    for case in ("S1-cda+5pct", "S2-rrc+10pct-full", "S3-aux+20pct-empty"):
        assert table.loc[case, "relative_error_percent"] < 0
    doc = json.loads((tmp_path / "v" / "validation.json").read_text())
    assert doc["mae_percent"] == pytest.approx(table["relative_error_percent"].abs().mean(), rel=1e-12)
    assert any("SYNTHETIC" in n for n in doc["notes"])


@pytest.mark.parametrize("content, where", [
    ("id,vehicle,measured_co2_g_per_km\na,v.json,500\nb,v.json,lots\n", "row 2 (line 3) measured_co2_g_per_km"),
    ("id,vehicle,measured_co2_g_per_km\na,v.json,500\na,v.json,510\n", "row 2 (line 3) id"),
    ("id,vehicle,measured_co2\na,v.json,500\n", "line 1 column 'measured_co2'"),
    ("id,vehicle,measured_co2_g_per_km,measured_series\na,v.json,500,nothere.csv\n", "row 1 (line 2) measured_series"),
    ("id,vehicle,measured_co2_g_per_km,payload_fraction\na,v.json,500,half\n", "row 1 (line 2) payload_fraction"),
    ("id,vehicle,measured_co2_g_per_km\na,,500\n", "row 1 (line 2) vehicle"),
])
def test_bad_cases_file_is_one_line(hes_command, tmp_path, content, where):
    path = tmp_path / "cases.csv"
    path.write_text(content)
    done = subprocess.run([hes_command, "validate", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert_one_line_error(done, path, where)


def test_bad_measured_series_names_file_row_and_column(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("time_s,engine_speed_rpm\n0,600\n1,abc\n")
    with pytest.raises(hes.InputError) as e:
        validation.read_series(str(path))
    assert e.value.field == f"{path} row 2 engine_speed_rpm"
    path.write_text("time_s,speed_kmh\n0,0\n")
    with pytest.raises(hes.InputError) as e:
        validation.read_series(str(path))
    assert "engine_speed_rpm or engine_torque_nm" in e.value.reason
