"""docs/robustness.md through every front end: loading overrides obey the vehicle file's rules
with one message, a given empty path is refused, outputs are renamed after a checked write (full
disk, file-size limit, full stdout: exit 4 and no file), no output overwrites an input, and no
NaN reaches a result (exit 3 naming the quantity)."""
import json
import math
import shlex
import subprocess

import numpy as np
import pytest

import hes
from hes import _core

FRONT_ENDS = ("hes", "hes_cli")


def run(command, *args, limit_kb=None, stdout=subprocess.PIPE):
    argv = [command, *map(str, args)]
    if limit_kb is not None:  # a file-size limit (ulimit -f, 1024-byte blocks) for this process only
        argv = ["bash", "-c", f"ulimit -f {limit_kb} && exec {shlex.join(argv)}"]
    return subprocess.run(argv, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=120)


@pytest.fixture(params=FRONT_ENDS)
def front_end(request, hes_command, hes_cli_command):
    return request.param, {"hes": hes_command, "hes_cli": hes_cli_command}[request.param]


def one_error_line(p, name, code):
    assert p.returncode == code, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    prefix = f"{name}: error: " if code != 3 else f"{name}: internal error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0][len(prefix):]


# (option, command-line text, Python value): each outside the file's rule for the field.
BAD_LOADING = [
    ("payload_fraction", "-0.5", -0.5), ("payload_fraction", "-1", -1.0), ("payload_fraction", "nan", math.nan),
    ("payload_fraction", "inf", math.inf), ("payload_fraction", "1.5", 1.5),
    ("passengers", "-1", -1), ("passengers", "2.5", 2.5), ("passengers", "1e9", 1e9), ("passengers", "1001", 1001),
    ("passengers", "nan", math.nan), ("passengers", "inf", math.inf),
]


def api_refusal(call):
    with pytest.raises(hes.InputError) as e:
        call()
    return str(e.value), e.value


@pytest.mark.parametrize("field, text, value", BAD_LOADING)
def test_a_bad_loading_override_is_refused_identically_everywhere(hes_command, hes_cli_command, field, text, value):
    option = "--" + field.replace("_", "-")
    messages = {one_error_line(run(hes_command, "run", option, text, "--quiet"), "hes", 2),
                one_error_line(run(hes_cli_command, "run", option, text, "--quiet"), "hes_cli", 2)}
    simulate, err = api_refusal(lambda: hes.simulate(**{field: value}, record_steps=False))
    assert err.field == field
    prepared, _ = api_refusal(lambda: hes.prepare().simulate(**{field: value}, record_steps=False))
    messages |= {simulate, prepared}
    assert len(messages) == 1, messages
    rule = "must lie in [0, 1]" if field == "payload_fraction" else "must be a whole number in [0, 1000]"
    assert messages.pop().startswith(f"{field}: {rule}, got ")


def test_a_whole_float_passenger_count_is_accepted_everywhere_with_the_same_numbers(hes_command, hes_cli_command, tmp_path):
    for name, command in (("hes", hes_command), ("hes_cli", hes_cli_command)):
        p = run(command, "run", "--passengers", "3.0", "--no-steps", "--quiet", "--out", tmp_path / name)
        assert p.returncode == 0, p.stderr
    a, b = ((tmp_path / n / "summary.json").read_bytes() for n in FRONT_ENDS)
    assert a == b
    doc = json.loads(a)
    assert doc["options"]["passengers"] == 3
    for three in (3.0, 3, np.int64(3), np.float32(3)):
        for r in (hes.simulate(passengers=three, record_steps=False),
                  hes.prepare().simulate(passengers=three, record_steps=False)):
            assert r.summary == doc["summary"]


@pytest.mark.parametrize("value", ["3", True, [1]])
def test_a_loading_override_that_is_not_a_number_is_an_input_error(value):
    _, err = api_refusal(lambda: hes.simulate(passengers=value, record_steps=False))
    assert err.field == "passengers" and err.reason.startswith("must be a number")


@pytest.mark.parametrize("args, role", [(["", "--cycle", ""], "vehicle"), (["--cycle", ""], "cycle")])
def test_a_given_empty_path_is_refused_not_the_embedded_default(front_end, args, role):
    name, command = front_end
    assert one_error_line(run(command, "run", *args, "--quiet"), name, 2) == f"{role} file: empty path"


def test_the_api_refuses_an_empty_path_too():
    for call in (lambda: hes.simulate(""), lambda: hes.simulate(None, ""), lambda: hes.prepare("")):
        _, err = api_refusal(call)
        assert err.reason == "empty path" and err.field in ("vehicle file", "cycle file")


@pytest.mark.parametrize("limit_kb", [0, 16, 200])  # nothing fits; the summary fits; half the step table fits
def test_a_file_size_limit_gives_exit_4_and_leaves_no_file(front_end, tmp_path, limit_kb):
    name, command = front_end
    out = tmp_path / "out"
    out.mkdir()
    p = run(command, "run", "--out", out, "--quiet", limit_kb=limit_kb)
    message = one_error_line(p, name, 4)
    assert "cannot write" in message and ("File too large" in message), message
    assert list(out.iterdir()) == []  # no summary.json, no truncated steps.csv, no temporary


def test_a_failed_write_keeps_the_older_result_whole(front_end, tmp_path):
    name, command = front_end
    out = tmp_path / "out"
    assert run(command, "run", "--out", out, "--quiet").returncode == 0
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    p = run(command, "run", "--payload-fraction", "1", "--out", out, "--quiet", limit_kb=200)
    one_error_line(p, name, 4)
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before


def test_stdout_to_a_full_device_exits_4(front_end):
    name, command = front_end
    with open("/dev/full", "w") as full:
        p = run(command, "run", "--no-steps", stdout=full)
    assert one_error_line(p, name, 4) == "cannot write standard output (No space left on device)"


def test_no_steps_removes_an_older_step_table(front_end, tmp_path):
    name, command = front_end
    assert run(command, "run", "--out", tmp_path, "--quiet").returncode == 0
    assert (tmp_path / "steps.csv").exists()
    p = run(command, "run", "--no-steps", "--out", tmp_path, "--quiet")
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in tmp_path.iterdir()) == ["summary.json"]
    assert json.loads((tmp_path / "summary.json").read_text())["options"]["record_steps"] is False


@pytest.mark.parametrize("input_name, role, extra", [
    ("steps.csv", "cycle", []), ("summary.json", "vehicle", []), ("steps.csv", "cycle", ["--no-steps"])])
def test_an_output_is_never_an_input_of_the_same_run(front_end, repo, tmp_path, input_name, role, extra):
    name, command = front_end
    source = repo / ("cycles/hes_demo_3phase.csv" if role == "cycle" else "vehicles/generic_medium_truck_6p3l.json")
    given = tmp_path / input_name
    given.write_bytes(source.read_bytes())
    args = ["--cycle", given] if role == "cycle" else [given]
    p = run(command, "run", *args, *extra, "--out", tmp_path, "--quiet")
    message = one_error_line(p, name, 2)
    assert message == (f'out: no output file is ever an input of the same run: "{tmp_path / input_name}" '
                       f"is the {role} file")
    assert given.read_bytes() == source.read_bytes()
    assert sorted(f.name for f in tmp_path.iterdir()) == [input_name]


def _absurd(repo, tmp_path, section, key, value):
    doc = json.loads((repo / "vehicles/generic_medium_truck_6p3l.json").read_text())
    doc[section][key] = value
    path = tmp_path / f"{key}.json"
    path.write_text(json.dumps(doc))
    return path


# Accepted by the vehicle file's rules today (finite, positive) but the run overflows.
ABSURD = [("vehicle", "curb_mass_kg", 1e308, "steps.grade_kw is nan"),
          ("engine", "inertia_kgm2", 1e308, "steps.brake_kw is inf")]


@pytest.mark.parametrize("section, key, value, diverged", ABSURD)
def test_a_diverged_run_is_exit_3_naming_the_quantity_and_writes_nothing(front_end, repo, tmp_path, section, key, value,
                                                                        diverged):
    name, command = front_end
    vehicle = _absurd(repo, tmp_path, section, key, value)
    out = tmp_path / "out"
    for extra in ([], ["--no-steps"]):
        message = one_error_line(run(command, "run", vehicle, *extra, "--out", out), name, 3)
        assert "diverged" in message and "no result written" in message
        if not extra:
            assert message.startswith(diverged + " at step "), message
        else:  # no step table: the summary field that diverged
            assert message.startswith("summary."), message
        assert not out.exists()


@pytest.mark.parametrize("section, key, value, diverged", ABSURD)
def test_the_api_raises_instead_of_returning_nan(repo, tmp_path, section, key, value, diverged):
    vehicle = _absurd(repo, tmp_path, section, key, value)
    with pytest.raises(hes._core.DivergedError, match="^" + diverged):
        hes.simulate(vehicle)
    with pytest.raises(hes._core.DivergedError, match="^" + diverged):
        hes.prepare(vehicle).simulate()
    with pytest.raises(hes._core.DivergedError, match="^summary"):
        hes.prepare(vehicle).simulate_many(None, [{"payload_fraction": 0.5}])


def test_a_sane_run_is_finite_everywhere():
    r = hes.simulate()
    assert r.steps.select_dtypes("number").map(math.isfinite).all().all()
    assert isinstance(_core.OutputError("x"), OSError)


def test_a_step_table_edited_to_nan_is_not_written(tmp_path):
    r = hes.simulate()
    r.steps.loc[5, "speed_kmh"] = math.nan  # the float columns are views of the C++ table
    with pytest.raises(hes._core.DivergedError, match=r"^steps.speed_kmh is nan at step 6 \(time_s 6\)"):
        r.write(tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_an_overflowing_vehicle_mass_is_an_error(repo, tmp_path):
    doc = json.loads((repo / "vehicles/generic_medium_truck_6p3l.json").read_text())
    doc["vehicle"]["curb_mass_kg"] = doc["vehicle"]["max_payload_kg"] = 1.7e308  # their sum is inf
    doc["vehicle"]["payload_fraction"] = 1.0
    with pytest.raises(hes._core.DivergedError, match="is (nan|inf)"):
        hes.simulate(doc, record_steps=False)
