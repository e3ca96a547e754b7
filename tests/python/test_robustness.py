"""docs/robustness.md through every front end: loading overrides obey the vehicle file's rules
with one message, a given empty path is refused, outputs are renamed after a checked write (full
disk, file-size limit, full stdout: exit 4 and no file), no output overwrites an input, and no
NaN reaches a result (exit 3 naming the quantity)."""
import json
import math
import os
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


# Absurd but finite values that once ran to NaN (exit 3): now outside the field's physical range
# (docs/robustness.md, rule 6), refused as bad input with the range, before anything runs.
ABSURD = [("vehicle", "curb_mass_kg", 1e308, "vehicle.curb_mass_kg: must lie in [100, 200000], got 1e+308"),
          ("engine", "inertia_kgm2", 1e308, "engine.inertia_kgm2: must lie in [0, 100], got 1e+308")]


@pytest.mark.parametrize("section, key, value, message", ABSURD)
def test_an_absurd_number_is_refused_with_its_range_everywhere(front_end, repo, tmp_path, section, key, value, message):
    name, command = front_end
    vehicle = _absurd(repo, tmp_path, section, key, value)
    out = tmp_path / "out"
    for extra in ([], ["--no-steps"]):
        assert one_error_line(run(command, "run", vehicle, *extra, "--out", out), name, 2) == message
        assert not out.exists()
    for call in (lambda: hes.simulate(vehicle), lambda: hes.prepare(vehicle).simulate()):
        assert api_refusal(call)[0] == message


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


def test_an_overflowing_vehicle_mass_is_refused_by_its_range(repo, tmp_path):
    doc = json.loads((repo / "vehicles/generic_medium_truck_6p3l.json").read_text())
    doc["vehicle"]["curb_mass_kg"] = doc["vehicle"]["max_payload_kg"] = 1.7e308  # their sum would be inf
    doc["vehicle"]["payload_fraction"] = 1.0
    _, err = api_refusal(lambda: hes.simulate(doc, record_steps=False))
    assert err.field == "vehicle.curb_mass_kg" and err.reason == "must lie in [100, 200000], got 1.7e+308"


# --- rules 7-10: text and bytes, one error path, warnings, text summaries --------------------------

WARN = {  # tests/data/warn/<file>: the field and the start of the warning each must give
    "cycle.gear__gear_1_at_80_kmh.csv": "cycle.gear: the imposed gears turn the engine beyond its full-load curve",
    "cycle.speed_kmh__idle_only.csv": "cycle.speed_kmh: the trace never moves",
    "cycle.gear__neutral_while_accelerating.csv": "cycle.gear: neutral while the trace needs traction",
    "cycle.altitude_m__noise.csv": "cycle.altitude_m: the altitude climbs",
    "cycle.gear__top_gear_at_walking_pace.csv": "cycle.gear: the imposed gears turn the engine below idle",
}


@pytest.mark.parametrize("name, start", WARN.items())
def test_suspicious_input_warns_on_stderr_and_in_summary_json(front_end, data_dir, tmp_path, name, start):
    prog, command = front_end
    cycle = data_dir / "warn" / name
    p = run(command, "run", "--cycle", cycle, "--no-steps", "--quiet", "--out", tmp_path)
    assert p.returncode == 0, p.stderr
    lines = p.stderr.strip().splitlines()
    assert any(line.startswith(f"{prog}: warning: {start}") for line in lines), lines
    document = json.loads((tmp_path / "summary.json").read_text())
    assert [f"{prog}: warning: {w}" for w in document["warnings"]] == lines
    assert hes.simulate(cycle=cycle, record_steps=False).warnings == document["warnings"]
    # --strict: exit 2, one line naming the field, nothing written
    strict_out = tmp_path / "strict"
    message = one_error_line(run(command, "run", "--cycle", cycle, "--strict", "--out", strict_out), prog, 2)
    assert message.startswith(start.split(": ", 1)[0] + ": ") and message.endswith("[strict]")
    assert not strict_out.exists()
    _, err = api_refusal(lambda: hes.simulate(cycle=cycle, strict=True))
    assert str(err) == message


def test_gear_1_at_80_kmh_names_the_engine_speed_it_asks(data_dir):
    # 80 km/h on the default truck in gear 1: v / r * i_fd * i_1, by hand from the vehicle file.
    doc = json.loads(hes.default_vehicle_text())
    r, fd, g1 = (doc["vehicle"]["tyre_dynamic_radius_m"], doc["final_drive"]["ratio"], doc["gearbox"]["gears"][0]["ratio"])
    rpm = 80 / 3.6 / r * fd * g1 * 60 / (2 * math.pi)
    w = hes.simulate(cycle=data_dir / "warn" / "cycle.gear__gear_1_at_80_kmh.csv", record_steps=False).warnings
    assert f"worst gear 1 at 80.0 km/h: {rpm:.0f} rpm" in w[0], (w, rpm)
    assert rpm > doc["engine"]["full_load_curve"]["speed_rpm"][-1]


def test_top_gear_at_walking_pace_names_the_engine_speed_and_the_slipping_time(data_dir):
    # 5 km/h in 6th: v / r * i_fd * i_6, by hand from the vehicle file; 30 one-second steps held there.
    doc = json.loads(hes.default_vehicle_text())
    r, fd, g6 = (doc["vehicle"]["tyre_dynamic_radius_m"], doc["final_drive"]["ratio"], doc["gearbox"]["gears"][5]["ratio"])
    rpm = 5 / 3.6 / r * fd * g6 * 60 / (2 * math.pi)
    assert rpm < doc["engine"]["idle_speed_rpm"] <= 5 / 3.6 / r * fd * doc["gearbox"]["gears"][0]["ratio"] * 60 / (2 * math.pi)
    w = hes.simulate(cycle=data_dir / "warn" / "cycle.gear__top_gear_at_walking_pace.csv", record_steps=False).warnings
    assert f"in 30 steps (30 s on a slipping or open clutch), worst gear 6 at 5.0 km/h: {rpm:.0f} rpm, row 2" in w[0], (w, rpm)


def test_a_launch_in_second_and_a_stop_in_third_are_not_a_slipping_gear():
    # Trucks start in 2nd (the clutch slips until the engine reaches idle) and brake to a stop in
    # gear with the clutch open: neither is a wrong gear column. 2nd held at 4 km/h after the
    # launch, where 1st would turn the engine above idle, is.
    launch = {"time_s": list(range(0, 26)),
              "speed_kmh": [0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 20, 20, 20, 20, 16, 12, 8, 4, 0, 0, 0, 0, 0, 0, 0],
              "gear": [2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 0, 0, 0, 0, 0, 0, 0]}
    assert not [w for w in hes.simulate(cycle=launch, record_steps=False).warnings if "below idle" in w]
    creep = {"time_s": list(range(0, 26)), "speed_kmh": [0, 2, 4] + [4] * 20 + [2, 0, 0], "gear": [2] * 25 + [0]}
    w = [w for w in hes.simulate(cycle=creep, record_steps=False).warnings if "below idle" in w]
    assert len(w) == 1 and "in 20 steps (20 s" in w[0], w


def test_a_clean_run_has_an_empty_warnings_list_and_strict_passes():
    r = hes.simulate(record_steps=False, strict=True)
    assert r.warnings == [] and r.document["warnings"] == []


def test_a_run_that_never_moves_prints_grams_per_hour_not_zero_per_km(front_end, data_dir):
    prog, command = front_end
    p = run(command, "run", "--cycle", data_dir / "warn" / "cycle.speed_kmh__idle_only.csv", "--no-steps")
    assert p.returncode == 0
    cycle_line = next(line for line in p.stdout.splitlines() if line.strip().startswith("cycle") and "sha256" not in line)
    assert "g/h" in cycle_line and "g/km" not in cycle_line and "does not move" in cycle_line, cycle_line
    r = hes.simulate(cycle=data_dir / "warn" / "cycle.speed_kmh__idle_only.csv", record_steps=False)
    assert r.summary["co2_g"] > 0 and r.summary["co2_g_per_km"] is None
    g_per_h = r.summary["co2_g"] / (r.summary["duration_s"] / 3600)
    assert f"CO2 {g_per_h:7.2f} g/h" in cycle_line


def test_a_run_that_moves_less_than_the_summary_shows_prints_grams_per_hour(front_end, tmp_path):
    # 1 mm in 600 s: 0.000 km in the text, where g/km would print some 10^8 (found by adv9). The
    # text gives g/h, and the run has a warning saying how far it moved.
    prog, command = front_end
    cycle = tmp_path / "creep.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n300,0.000012\n600,0\n")
    p = run(command, "run", "--cycle", cycle, "--no-steps")
    assert p.returncode == 0, p.stderr
    cycle_line = next(line for line in p.stdout.splitlines() if line.strip().startswith("cycle") and "sha256" not in line)
    assert "g/h" in cycle_line and "g/km" not in cycle_line and "moves" in cycle_line, cycle_line
    assert "km/L" not in p.stdout
    r = hes.simulate(cycle=cycle, record_steps=False)
    assert 0 < r.summary["distance_km"] < 0.0005
    assert any(w.startswith("cycle.speed_kmh: the vehicle moves only") for w in r.warnings), r.warnings
    assert "the vehicle moves only" in p.stderr


def test_a_given_downshift_threshold_is_kept_and_warned_not_lowered(repo):
    doc = json.loads((repo / "vehicles/generic_medium_truck_6p3l.json").read_text())
    doc["gearbox"]["gears"][2]["downshift_threshold"] = 0.9  # above the landing speed of an upshift from gear 2
    r = hes.simulate(doc, record_steps=False)
    assert any(w.startswith("gearbox.gears[2].downshift_threshold: 0.9 lies above") for w in r.warnings), r.warnings
    assert hes.load_vehicle(doc)[0].shift_thresholds[2][1] == 0.9


@pytest.mark.parametrize("args", [["--passengers", "2.5"], ["--passengers", "1e9"], ["--payload-fraction", "nan"]])
def test_certify_refuses_loading_with_the_rule_of_hes_run(hes_command, args):
    run_message = one_error_line(run(hes_command, "run", *args, "--quiet"), "hes", 2)
    certify_message = one_error_line(run(hes_command, "certify", *args, "--quiet"), "hes", 2)
    assert certify_message == run_message
    field, value = args[0][2:].replace("-", "_"), float(args[1])
    _, err = api_refusal(lambda: hes.certify(**{field: value}, record_steps=False))
    assert str(err) == run_message


def test_certify_strict_and_warnings(hes_command, data_dir):
    cycle = data_dir / "warn" / "cycle.speed_kmh__idle_only.csv"
    _, err = api_refusal(lambda: hes.certify(cycle=cycle, real_road=False, phase_boundaries_s=(200, 400), strict=True))
    assert err.field == "cycle.speed_kmh" and err.reason.endswith("[strict]")


def test_batch_refuses_loading_with_the_same_message():
    frame = hes.batch([{"passengers": 1e9}, {"passengers": 3.0}])  # out of range: that run's error
    assert frame["status"].tolist() == ["error", "ok"]
    assert "passengers: must be a whole number in [0, 1000], got 1000000000" in frame["error"][0]
    _, err = api_refusal(lambda: hes.batch([{"passengers": 2.5}]))  # not whole: a malformed run list
    assert err.field == "runs[0].passengers" and err.reason == "must be a whole number in [0, 1000], got 2.5"


def test_non_utf8_path_and_non_utf8_bytes_give_one_printable_line(front_end, tmp_path, data_dir):
    prog, command = front_end
    odd = tmp_path / "caf\udce9.csv"  # a file name with the byte 0xE9 (not UTF-8)
    with open(os.fsencode(odd), "wb") as f:
        f.write((data_dir / "bad" / "cycle file__latin1_phase.csv").read_bytes())
    p = subprocess.run([command, "run", "--cycle", os.fsencode(odd), "--quiet"], capture_output=True, timeout=120)
    text = p.stderr.decode("utf-8")
    assert p.returncode == 2 and len(text.strip().splitlines()) == 1 and "Traceback" not in text, text
    assert text.strip() == f"{prog}: error: cycle file: is not valid UTF-8: byte 0xFC at line 2 (save the file as UTF-8)"
    # the same file under a valid name that runs: the odd path itself is fine
    good = tmp_path / "caf\udce9_ok.csv"
    with open(os.fsencode(good), "wb") as f:
        f.write(b"time_s,speed_kmh\n0,0\n10,20\n20,0\n")
    p = subprocess.run([command, "run", "--cycle", os.fsencode(good), "--no-steps"], capture_output=True, timeout=120)
    assert p.returncode == 0, p.stderr
    p.stdout.decode("utf-8")


def test_a_path_that_starts_with_a_brace_is_a_path(tmp_path, data_dir):
    path = tmp_path / "{odd}.json"
    path.write_bytes((data_dir / "small_vehicle.json").read_bytes())
    r = hes.simulate(str(path), record_steps=False)
    assert r.document["inputs"][0]["source"] == str(path)


def test_a_huge_cell_gives_a_short_line_and_dev_zero_is_not_read_whole(front_end, tmp_path):
    prog, command = front_end
    cycle = tmp_path / "huge.csv"
    cycle.write_text("time_s,speed_kmh\n0,0\n1," + "7" * 5_000_000 + "\n")
    message = one_error_line(run(command, "run", "--cycle", cycle, "--quiet"), prog, 2)
    assert message == "cycle.speed_kmh: not a number: a cell of 5000000 characters, line 3"
    message = one_error_line(run(command, "run", "--cycle", "/dev/zero", "--quiet"), prog, 2)
    assert message == 'cycle file: "/dev/zero" is larger than the input limit of 64 MiB'
    _, err = api_refusal(lambda: hes.simulate(cycle="/dev/zero"))
    assert str(err) == message


def test_vecto_import_of_a_missing_job_says_the_job_is_missing(hes_command, tmp_path):
    message = one_error_line(run(hes_command, "vecto", "import", tmp_path / "nope.vecto", "--out", tmp_path / "o"), "hes", 2)
    assert message == f"job file: cannot open '{tmp_path / 'nope.vecto'}' (no such file)"


@pytest.mark.parametrize("kind", ["missing", "directory", "through a file"])
def test_a_file_that_cannot_be_opened_gives_the_same_reason_everywhere(front_end, tmp_path, kind):
    prog, command = front_end
    (tmp_path / "plain").write_text("x")
    path = {"missing": tmp_path / "nope.json", "directory": tmp_path, "through a file": tmp_path / "plain" / "v.json"}[kind]
    expected = {"missing": f'vehicle file: cannot open "{path}" (No such file or directory)',
                "directory": f'vehicle file: "{path}" is a directory',
                "through a file": f'vehicle file: cannot open "{path}" (Not a directory)'}[kind]
    assert one_error_line(run(command, "run", path, "--quiet"), prog, 2) == expected
    assert api_refusal(lambda: hes.simulate(path, record_steps=False))[0] == expected
    cycle_expected = expected.replace("vehicle file", "cycle file")
    assert api_refusal(lambda: hes.simulate(cycle=path, record_steps=False))[0] == cycle_expected
    assert api_refusal(lambda: hes.cycles.read_cycle(path))[0] == cycle_expected


def test_every_python_reader_stops_at_the_input_limit():
    limit = 'is larger than the input limit of 64 MiB'
    assert limit in api_refusal(lambda: hes.cycles.read_cycle("/dev/zero"))[0]
    assert limit in api_refusal(lambda: hes.cycles.real_road_cycle("/dev/zero"))[0]
    from hes import fleet

    assert limit in api_refusal(lambda: fleet.statistics(registrations="/dev/zero"))[0]
