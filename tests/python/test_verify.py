"""Audit trail and `hes verify`: every result records the tool's version and build id, its options and
the SHA-256 of each input; `hes verify` re-runs it and finds an untouched result identical, and names
the input or the number that differs otherwise (exit 1), with exit 2 for a result it cannot re-run."""
import hashlib
import json
import re
import shutil
import subprocess

import pytest

import hes
from hes import _core
from hes.verify import verify

SMALL = "tests/data/small_vehicle.json"
ALTITUDE = "tests/golden/cycles/altitude.csv"


def run(command, *args, cwd=None):
    return subprocess.run([command, *map(str, args)], capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.fixture
def inputs(tmp_path, repo):
    """Copies of a vehicle and a cycle in tmp_path/in, so a test may change them."""
    d = tmp_path / "in"
    d.mkdir()
    shutil.copy(repo / SMALL, d / "truck.json")
    shutil.copy(repo / ALTITUDE, d / "hills.csv")
    return d


@pytest.fixture
def result(tmp_path, inputs, hes_command):
    out = tmp_path / "result"
    p = run(hes_command, "run", inputs / "truck.json", "--cycle", inputs / "hills.csv", "--payload-fraction", "0.75",
            "--option", "fuel_map=vecto_triangulated", "--option", "gearbox_inertia_kgm2=0.123456789", "--quiet",
            "--out", out)
    assert p.returncode == 0, p.stderr
    return out


def test_summary_records_tool_build_options_and_every_input(result, inputs):
    doc = json.loads((result / "summary.json").read_text())
    assert doc["tool"]["version"] == _core.version()
    assert re.fullmatch(r"[0-9a-f]{16}", doc["tool"]["build_id"]) and doc["tool"]["build_id"] == _core.build_id()
    assert doc["tool"]["compiler"] == _core.build_compiler()
    by_role = {i["role"]: i for i in doc["inputs"]}
    for role, name in (("vehicle", "truck.json"), ("cycle", "hills.csv")):
        assert by_role[role]["source"] == str(inputs / name)
        assert by_role[role]["sha256"] == hashlib.sha256((inputs / name).read_bytes()).hexdigest()
    assert doc["options"]["payload_fraction"] == 0.75
    assert doc["options"]["model"]["fuel_map"] == "vecto_triangulated"
    # A number option is recorded so that it reads back to the same double (not %g's 0.123457).
    assert float(doc["options"]["model"]["gearbox_inertia_kgm2"]) == 0.123456789


def test_hes_cli_and_python_record_the_same_build(tmp_path, hes_cli_command, repo):
    p = run(hes_cli_command, "run", "--quiet", "--out", tmp_path, cwd=repo)
    assert p.returncode == 0, p.stderr
    tool = json.loads((tmp_path / "summary.json").read_text())["tool"]
    assert tool["build_id"] == _core.build_id()  # one source, one id, whichever front end


def test_untouched_result_is_identical(result, hes_command):
    p = run(hes_command, "verify", result)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "identical" in p.stdout.splitlines()[-1]
    n = int(re.search(r"every one of (\d+) values", p.stdout).group(1))
    steps = (result / "steps.csv").read_text().count("\n") - 1
    assert n > steps * 20  # every step-table cell counted, not only the summary


def test_changed_input_is_named(result, inputs, hes_command):
    text = (inputs / "truck.json").read_text()
    (inputs / "truck.json").write_text(text.replace('"curb_mass_kg": 6000', '"curb_mass_kg": 6100'))
    p = run(hes_command, "verify", result)
    assert p.returncode == 1, p.stdout + p.stderr
    lines = [line for line in p.stdout.splitlines() if "differs:" in line]
    assert "input vehicle" in lines[0] and str(inputs / "truck.json") in lines[0]
    assert hashlib.sha256((inputs / "truck.json").read_bytes()).hexdigest() in lines[0]
    assert not any("input cycle" in line for line in lines)
    # A heavier truck burns more: the re-run's numbers differ too, and are named.
    assert any("summary.json: summary.co2_g_per_km" in line for line in lines)


def test_changed_number_in_summary_is_named(result, hes_command):
    doc = json.loads((result / "summary.json").read_text())
    value = doc["phases"]["rural"]["fuel_g_per_km"]
    text = (result / "summary.json").read_text()
    old = f'"fuel_g_per_km": {json.dumps(value)}'
    assert text.count(old) == 1
    (result / "summary.json").write_text(text.replace(old, f'"fuel_g_per_km": {json.dumps(value * (1 + 2**-50))}'))
    p = run(hes_command, "verify", result)
    assert p.returncode == 1
    differs = [line for line in p.stdout.splitlines() if "differs:" in line]
    assert len(differs) == 1 and "summary.json: phases.rural.fuel_g_per_km" in differs[0], p.stdout


def test_changed_cell_in_steps_is_named(result, hes_command):
    lines = (result / "steps.csv").read_text().split("\n")
    header = lines[0].split(",")
    col = header.index("fuel_rate_g_per_s")
    row = lines[101].split(",")
    row[col] = row[col] + "1" if "." in row[col] else row[col] + ".5"
    lines[101] = ",".join(row)
    (result / "steps.csv").write_text("\n".join(lines))
    p = run(hes_command, "verify", result)
    assert p.returncode == 1
    differs = [line for line in p.stdout.splitlines() if "differs:" in line]
    assert len(differs) == 1 and f"steps.csv row 101 (time_s {row[0]}), column fuel_rate_g_per_s" in differs[0], p.stdout


def test_inputs_elsewhere_need_inputs_dir(result, inputs, tmp_path, hes_command):
    moved = tmp_path / "moved"
    shutil.move(str(inputs), moved)
    p = run(hes_command, "verify", result)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "inputs.vehicle" in p.stderr, p.stderr
    p = run(hes_command, "verify", result, "--inputs", moved)
    assert p.returncode == 0, p.stdout + p.stderr
    (moved / "truck.json").rename(moved / "renamed.json")  # found by its SHA-256
    assert run(hes_command, "verify", result, "--inputs", moved).returncode == 0


def test_hes_cli_result_verifies(tmp_path, hes_cli_command, hes_command, repo):
    out = tmp_path / "r"
    assert run(hes_cli_command, "run", SMALL, "--cycle", "cycles/hes_demo_3phase.csv", "--model", "vecto",
               "--option", "rolling_resistance=paper", "--no-steps", "--quiet", "--out", out, cwd=repo).returncode == 0
    p = run(hes_command, "verify", out, cwd=repo)
    assert p.returncode == 0, p.stdout + p.stderr
    p = run(hes_command, "verify", out, cwd=out)  # relative input paths read from elsewhere: not found
    assert p.returncode == 2 and "inputs.vehicle" in p.stderr


def test_embedded_default_run_verifies(tmp_path, hes_command):
    assert run(hes_command, "run", "--quiet", "--out", tmp_path).returncode == 0
    assert run(hes_command, "verify", tmp_path).returncode == 0


def test_certificate_verifies_and_a_changed_weighted_figure_is_named(tmp_path, hes_command, repo):
    out = tmp_path / "cert"
    p = run(hes_command, "certify", "--quiet", "--out", out, "--factors", "2:3:5", cwd=repo)
    assert p.returncode == 0, p.stderr
    p = run(hes_command, "verify", out)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "certificate.json" in p.stdout.splitlines()[-1]
    cert = json.loads((out / "certificate.json").read_text())
    text = (out / "certificate.json").read_text()
    old = json.dumps(cert["weighted"]["co2_g_per_km"])
    assert text.count(old) == 1
    (out / "certificate.json").write_text(text.replace(old, old + "1" if "." in old else old + ".1"))
    p = run(hes_command, "verify", out)
    assert p.returncode == 1
    differs = [line for line in p.stdout.splitlines() if "differs:" in line]
    assert len(differs) == 1 and "certificate.json: weighted.co2_g_per_km" in differs[0], p.stdout


def test_prepared_variant_is_recorded_and_verifies(tmp_path, repo):
    prepared = hes.prepare(str(repo / SMALL))
    prepared.simulate(str(repo / ALTITUDE), cda_m2=4.25, final_drive_ratio=3.9, record_steps=False).write(tmp_path)
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc["options"]["variant"] == {"cda_m2": 4.25, "final_drive_ratio": 3.9}
    report = verify(tmp_path)
    assert report.ok, report.differences
    # Without the variant the figures differ: the record is what makes the run repeatable.
    del doc["options"]["variant"]
    (tmp_path / "summary.json").write_text(json.dumps(doc, indent=2))
    assert not verify(tmp_path).ok


def test_result_from_python_data_cannot_be_rerun_without_the_file(tmp_path, repo):
    vehicle = json.loads((repo / SMALL).read_text())
    hes.simulate(vehicle, record_steps=False).write(tmp_path)
    with pytest.raises(hes.InputError) as e:
        verify(tmp_path)
    assert e.value.field == "inputs.vehicle" and "python:dict" in e.value.reason


@pytest.mark.parametrize("make, field", [
    (lambda d: None, "RESULT_DIR"),
    (lambda d: (d / "summary.json").write_text("{not json"), "summary.json"),
    (lambda d: (d / "summary.json").write_text("{}"), "summary.json"),
])
def test_bad_result_dir_exits_2_with_one_line(tmp_path, hes_command, make, field):
    make(tmp_path)
    p = run(hes_command, "verify", tmp_path)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and field in p.stderr, p.stderr


@pytest.mark.parametrize("source", [None, 7, ""])
def test_a_record_without_a_source_path_exits_2_naming_it(result, hes_command, source):
    """An edited summary.json whose vehicle record has no usable source: one line naming the field, not
    a look-up of the file "None"."""
    doc = json.loads((result / "summary.json").read_text())
    vehicle = next(r for r in doc["inputs"] if r["role"] == "vehicle")
    vehicle["source"] = source
    (result / "summary.json").write_text(json.dumps(doc, indent=1))
    p = run(hes_command, "verify", result)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "inputs.vehicle.source" in p.stderr and "cannot be found" in p.stderr and '"None"' not in p.stderr, p.stderr
