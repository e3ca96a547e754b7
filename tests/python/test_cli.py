"""Both command lines: same options, same files to the last digit, exit 2 with one line on bad input."""
import json
import subprocess

import pytest

import hes


def run(command, *args):
    return subprocess.run([command, *map(str, args)], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("extra", [[], ["tests/data/small_vehicle.json", "--cycle", "cycles/hes_demo_3phase.csv",
                                         "--payload-fraction", "1", "--passengers", "2"]])
def test_hes_run_and_hes_cli_write_identical_files(tmp_path, repo, hes_command, hes_cli_command, extra):
    extra = [str(repo / a) if a.endswith((".json", ".csv")) else a for a in extra]
    a, b = tmp_path / "python", tmp_path / "cpp"
    pa = run(hes_command, "run", *extra, "--out", a)
    pb = run(hes_cli_command, "run", *extra, "--out", b)
    assert pa.returncode == 0 and pb.returncode == 0, (pa.stderr, pb.stderr)
    assert pa.stdout == pb.stdout
    for name in ("summary.json", "steps.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    doc = json.loads((a / "summary.json").read_text())
    assert doc["tool"] == {"name": "hes", "version": hes.__version__, "build_id": hes._core.build_id(),
                           "compiler": hes._core.build_compiler()}
    if extra:
        assert doc["inputs"][0]["sha256"] == hes._core.sha256_hex((repo / "tests/data/small_vehicle.json").read_bytes())
        assert doc["vehicle"]["mass_kg"] == 6000 + 4000 + 2 * 65
    # The API gives the same numbers as the files.
    api = hes.simulate(*(extra[:1] or [None]), cycle=extra[2] if extra else None,
                       payload_fraction=1.0 if extra else None, passengers=2 if extra else None)
    assert api.summary == doc["summary"]


def test_default_run_prints_a_summary(hes_command):
    p = run(hes_command, "run")
    assert p.returncode == 0
    assert "CO2" in p.stdout and "urban" in p.stdout and "motorway" in p.stdout


def test_no_steps_writes_only_the_summary(tmp_path, hes_cli_command):
    p = run(hes_cli_command, "run", "--no-steps", "--quiet", "--out", tmp_path)
    assert p.returncode == 0 and p.stdout == ""
    assert (tmp_path / "summary.json").exists() and not (tmp_path / "steps.csv").exists()


def test_bad_input_exits_2_with_one_line_naming_the_field(data_dir, hes_command, hes_cli_command):
    # hes_cli (a C++ process, milliseconds) on every file; the Python `hes` process (about a second
    # to start) on every tenth: test_corpus.py runs each file through `hes` in-process already.
    for i, path in enumerate(sorted((data_dir / "bad").iterdir())):
        field = path.name.split("__")[0]
        args = ["run", "--cycle", path] if path.suffix == ".csv" else ["run", path]
        for command in ((hes_command, hes_cli_command) if i % 10 == 0 else (hes_cli_command,)):
            p = run(command, *args, "--quiet")
            assert p.returncode == 2, (command, path.name, p.stderr)
            lines = p.stderr.strip().splitlines()
            assert len(lines) == 1 and field in lines[0], (command, path.name, p.stderr)


@pytest.mark.parametrize("args", [["run", "--payload-fraction", "abc"], ["run", "--payload-fraction", "3"],
                                  ["run", "--bogus"], ["run", "/nonexistent.json"], ["run", "--cycle", "/nope.csv"]])
def test_bad_options_exit_2(args, hes_command, hes_cli_command):
    for command in (hes_command, hes_cli_command):
        p = run(command, *args)
        assert p.returncode == 2, (command, args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_versions_agree(repo, hes_cli_command):
    import re
    pyproject = re.search(r'^version = "([^"]+)"', (repo / "pyproject.toml").read_text(), re.M).group(1)
    cmake = re.search(r"project\(hes VERSION ([0-9.]+)", (repo / "CMakeLists.txt").read_text()).group(1)
    assert pyproject == cmake == hes.__version__
    assert run(hes_cli_command, "--version").stdout.strip() == f"hes {hes.__version__}"


def test_model_options_are_the_same_on_both_command_lines_and_recorded(tmp_path, hes_command, hes_cli_command):
    args = ["run", "--model", "vecto", "--option", "rolling_resistance=paper", "--option", "fuel_map=bilinear",
            "--whtc-weights-outside-phases", "0.2", "0.3", "0.5", "--no-steps"]
    a, b = tmp_path / "python", tmp_path / "cpp"
    assert run(hes_command, *args, "--out", a).returncode == 0
    assert run(hes_cli_command, *args, "--out", b).returncode == 0
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()
    doc = json.loads((a / "summary.json").read_text())
    assert doc["options"]["model"]["step"] == "vecto_end_of_step"
    assert doc["options"]["model"]["fuel_map"] == "bilinear"
    assert doc["options"]["whtc_weights_without_phase"] == {"urban": 0.2, "rural": 0.3, "motorway": 0.5}
    for bad in (["--model", "gem"], ["--option", "fuel_map=spline"], ["--option", "nonsense"],
                ["--whtc-weights-outside-phases", "1", "1", "1"]):
        for command in (hes_command, hes_cli_command):
            p = run(command, "run", *bad)
            assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, (command, bad, p.stderr)


def test_old_whtc_weights_name_still_works_with_a_warning(tmp_path, hes_command, hes_cli_command):
    """--whtc-weights was renamed --whtc-weights-outside-phases (it is not the Table 2 weighting);
    the old name gives the same files on both command lines and says it is deprecated."""
    for command in (hes_command, hes_cli_command):
        new, old = tmp_path / (command[-3:] + "new"), tmp_path / (command[-3:] + "old")
        a = run(command, "run", "--whtc-weights-outside-phases", "0.2", "0.3", "0.5", "--no-steps", "--quiet", "--out", new)
        b = run(command, "run", "--whtc-weights", "0.2", "0.3", "0.5", "--no-steps", "--quiet", "--out", old)
        assert a.returncode == 0 and b.returncode == 0 and a.stderr == ""
        assert "deprecated" in b.stderr and "--whtc-weights-outside-phases" in b.stderr
        assert (new / "summary.json").read_bytes() == (old / "summary.json").read_bytes()
    help_text = " ".join(run(hes_command, "run", "--help").stdout.split())
    assert "--whtc-weights-outside-phases" in help_text and "NOT the Table 2" in help_text


def test_an_option_value_starting_with_a_dash_gets_the_equals_form_named(hes_command):
    # argparse reads -1:1:1 as an option, not as the value of --factors; the line says how to write it.
    r = run(hes_command, "certify", "--factors", "-1:1:1")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "hes: error: argument --factors: expected one argument (a value that starts with '-' is written --factors=VALUE)"
    ]
    # Written that way it reaches the factor check, which refuses a negative weight.
    r = run(hes_command, "certify", "--factors=-1:1:1")
    assert r.returncode == 2 and "factors: weights must be finite, >= 0" in r.stderr
