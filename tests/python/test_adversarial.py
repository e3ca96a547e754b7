"""Regression tests of the adversarial retry of issue 9 (helper adv9) for what the file corpus
(tests/data/bad_cases.tsv) cannot hold: a named pipe as an input, a result whose input file
name is not UTF-8, and `hes verify` on records that point outside --inputs or at another file."""
import json
import os
import shutil
import subprocess

import pytest

from conftest import REPO

SMALL = REPO / "tests" / "data" / "small_vehicle.json"


def run(command, *args, timeout=60):
    return subprocess.run([os.fsencode(str(command)), *(a if isinstance(a, bytes) else os.fsencode(str(a)) for a in args)],
                          capture_output=True, timeout=timeout)


def one_line(p, code, prog, text):
    err = p.stderr.decode()
    assert p.returncode == code, (p.returncode, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: ") and text in lines[0], err
    return lines[0]


@pytest.mark.parametrize("role", ["vehicle", "cycle"])
def test_a_named_pipe_without_a_writer_is_refused_not_waited_for(tmp_path, hes_command, hes_cli_command, role):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    args = [fifo] if role == "vehicle" else ["--cycle", fifo]
    for command, prog in ((hes_cli_command, "hes_cli"), (hes_command, "hes")):
        p = run(command, "run", *args, "--quiet", timeout=30)  # it hung for ever before (blocked in open)
        assert p.returncode == 2, p.stderr
        assert len(p.stderr.decode().strip().splitlines()) == 1 and p.stderr.decode().startswith(f"{prog}: error: {role}")


def test_a_named_pipe_that_is_written_is_read(tmp_path, hes_cli_command):
    # The bytes are in the pipe before hes_cli opens it (a writer started beside it raced the
    # open: read first, the pipe has no writer and reads as empty). A reader end held here lets the
    # writer open without blocking and keeps the written bytes in the pipe after it closes.
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    data = SMALL.read_bytes()
    assert len(data) < 65536  # fits the pipe's buffer: the write does not wait for hes_cli
    held = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        writer = os.open(fifo, os.O_WRONLY)
        os.write(writer, data)
        os.close(writer)
        p = run(hes_cli_command, "run", fifo, "--quiet", timeout=30)
    finally:
        os.close(held)
    assert p.returncode == 0, p.stderr


def test_hes_verify_finds_an_input_whose_file_name_is_not_utf8(tmp_path, hes_command, hes_cli_command):
    folder = os.fsencode(str(tmp_path))
    vehicle = folder + b"/truck\xff.json"
    with open(vehicle, "wb") as f:
        f.write(SMALL.read_bytes())
    for command in (hes_command, hes_cli_command):
        out = tmp_path / f"out-{os.path.basename(command)}"
        assert run(command, "run", vehicle, "--out", out, "--quiet").returncode == 0
        doc = json.loads((out / "summary.json").read_text())
        assert doc["inputs"][0]["source"].endswith("truck\ufffd.json")  # summary.json is UTF-8: the byte is U+FFFD
        p = run(hes_command, "verify", out)
        assert p.returncode == 0, p.stdout.decode() + p.stderr.decode()  # was exit 2: "not found"


@pytest.fixture
def result(tmp_path, hes_command):
    inputs = tmp_path / "in"
    inputs.mkdir()
    shutil.copy(SMALL, inputs / "truck.json")
    out = tmp_path / "result"
    assert run(hes_command, "run", inputs / "truck.json", "--out", out, "--quiet").returncode == 0
    return out


def tamper(result, source):
    path = result / "summary.json"
    doc = json.loads(path.read_text())
    doc["inputs"][0]["source"] = source
    path.write_text(json.dumps(doc, indent=1))


def test_hes_verify_inputs_dir_is_not_left_by_a_recorded_relative_path(tmp_path, result, hes_command):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    shutil.copy(SMALL, tmp_path / "outside.json")  # the right content, but beside DIR, not in it
    tamper(result, "../outside.json")  # DIR/../outside.json exists: it was read from there before
    p = run(hes_command, "verify", result, "--inputs", inputs)
    one_line(p, 2, "hes", 'inputs.vehicle: no file "outside.json"')
    shutil.copy(SMALL, inputs / "outside.json")  # by its name inside DIR: found
    assert run(hes_command, "verify", result, "--inputs", inputs).returncode == 0


def test_hes_verify_of_a_record_pointing_at_another_file_says_differs_without_its_content(tmp_path, result, hes_command):
    other = tmp_path / "passwd"
    other.write_text("root:x:0:0:secret\n")
    tamper(result, str(other))
    p = run(hes_command, "verify", result)
    assert p.returncode == 1, p.stderr  # a result that does not reproduce; was exit 2 quoting the file's first bytes
    text = p.stdout.decode() + p.stderr.decode()
    assert "input vehicle" in text and "was refused as bad input (field vehicle file)" in text
    assert "root" not in text.replace(str(tmp_path), "") and "Traceback" not in text


IDLE_URBAN = "time_s,speed_kmh,phase\n0,0,urban\n100,0,urban\n101,0,rural\n200,60,rural\n201,60,motorway\n400,80,motorway\n"


@pytest.mark.parametrize("factors", [None, "0:1:1"])  # weighted, or weight 0 but still reported per phase
def test_certify_with_a_phase_that_never_moves_is_bad_input_not_a_crash(tmp_path, hes_command, factors):
    import hes

    cycle = tmp_path / "idle_urban.csv"
    cycle.write_text(IDLE_URBAN)
    with pytest.raises(hes.InputError) as e:  # was weighted co2_g_per_km None with no warning
        hes.certify(cycle=cycle, factors=factors)
    assert e.value.field == "cycle.phase" and "the urban phase" in e.value.reason and "covers no distance" in e.value.reason
    out = tmp_path / "out"
    p = run(hes_command, "certify", "--cycle", cycle, "--out", out, "--quiet", *(["--factors", factors] if factors else []))
    one_line(p, 2, "hes", "cycle.phase: the urban phase")  # was exit 3, TypeError in the report's bar chart
    assert not out.exists() or os.listdir(out) == []


@pytest.mark.parametrize("verb", ["run", "import"])
def test_a_vecto_job_that_is_a_device_or_a_pipe_is_named_once(tmp_path, hes_command, verb):
    # hes.InputError is a ValueError: the reader once caught its own "not a regular file" and
    # wrapped it again ("null: cannot read file (null: not a regular file)").
    os.mkfifo(tmp_path / "job.vecto")
    for job, name in (("/dev/null", "null"), (tmp_path / "job.vecto", "job.vecto")):
        line = one_line(run(hes_command, "vecto", verb, job, "--out", tmp_path / "o"), 2, "hes", "")
        assert line.count(name) == 1 and "cannot read file" not in line and "no such file" not in line, line
        assert "not a regular file" in line, line


def test_a_json_cases_file_with_a_key_twice_is_refused_not_the_last_value_taken(tmp_path, hes_command):
    case = (f'{{"id": "a", "vehicle": "{SMALL}", "measured_co2_g_per_km": 600, '
            f'"measured_co2_g_per_km": 700}}')
    (tmp_path / "cases.json").write_text(f"[{case}]")
    line = one_line(run(hes_command, "validate", tmp_path / "cases.json", "--out", tmp_path / "o", "--no-plots"), 2,
                    "hes", "measured_co2_g_per_km: appears twice in the same object")
    assert "cases.json" in line and not (tmp_path / "o").exists()


def test_verify_refuses_a_result_with_a_key_twice(tmp_path, hes_command):
    assert run(hes_command, "run", SMALL, "--no-steps", "--quiet", "--out", tmp_path / "r").returncode == 0
    summary = tmp_path / "r" / "summary.json"
    text = summary.read_text()
    head, rest = text.split('"co2_g_per_km": ', 1)
    summary.write_text(head + '"co2_g_per_km": 1.0, "co2_g_per_km": ' + rest)  # which one did the run record?
    one_line(run(hes_command, "verify", tmp_path / "r"), 2, "hes", "co2_g_per_km appears twice in the same object")


def test_a_measured_series_that_cannot_be_read_says_why(tmp_path, hes_command):
    for series, why in (("/dev/zero", "not a regular file"), (tmp_path / "nope.csv", "No such file or directory")):
        (tmp_path / "cases.csv").write_text(f"id,vehicle,measured_co2_g_per_km,measured_series\na,{SMALL},600,{series}\n")
        one_line(run(hes_command, "validate", tmp_path / "cases.csv", "--out", tmp_path / "o", "--no-plots"), 2, "hes",
                 f'measured_series: cannot open "{series}" ({why})')


def test_a_column_twice_in_a_cases_fleet_or_statistics_header_is_refused(tmp_path, hes_command):
    # The fleet reader gave an internal error (pandas: arrays of unequal length); the cases reader
    # kept one of the two silently.
    (tmp_path / "cases.csv").write_text(f"id,vehicle,measured_co2_g_per_km,id\na,{SMALL},600,b\n")
    one_line(run(hes_command, "validate", tmp_path / "cases.csv", "--out", tmp_path / "o", "--no-plots"), 2, "hes",
             "cases.csv line 1 column 'id': appears twice in the header")
    (tmp_path / "fleet.csv").write_text(f"type,vehicle,share,type\ntractor,{SMALL},1,bus\n")
    one_line(run(hes_command, "fleet", tmp_path / "fleet.csv", "--out", tmp_path / "f"), 2, "hes",
             "fleet.csv: type: column appears twice in the header")
    (tmp_path / "fleet.csv").write_text(f"type,vehicle,share\ntractor,{SMALL},1\n")
    (tmp_path / "reg.csv").write_text("year,type,vehicles,year\n2015,tractor,5,2016\n")
    one_line(run(hes_command, "fleet", tmp_path / "fleet.csv", "--registrations", tmp_path / "reg.csv", "--out",
                 tmp_path / "f"), 2, "hes", "reg.csv: year: column appears twice in the header")
    assert not (tmp_path / "o").exists() and not (tmp_path / "f").exists()
