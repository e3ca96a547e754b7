"""docs/robustness.md rule 3 for the front ends beyond `hes run` / `hes_cli run` (those are in
test_robustness.py): `hes certify`, `hes batch` and `hes vecto run` write every file through a
temporary file that is renamed after a checked write, flush and fsync; a file-size limit
(`ulimit -f`, RLIMIT_FSIZE, in the child process only) is exit 4 with one line and leaves the
folder as it was: no truncated file, no temporary, no new summary beside an older table."""
import json
import os
import shlex
import subprocess

import pytest

import hes
from hes import outputs

from test_vecto_run import engineering_job


def run(command, *args, limit_kb=None, env=None):
    argv = [command, *map(str, args)]
    if limit_kb is not None:  # a file-size limit (1024-byte blocks) for this process only
        argv = ["bash", "-c", f"ulimit -f {limit_kb} && exec {shlex.join(argv)}"]
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env)


def exit_4_one_line(p):
    assert p.returncode == 4, (p.returncode, p.stdout[-500:], p.stderr[-2000:])
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert lines[0].startswith('hes: error: cannot write "') and "(File too large)" in lines[0], lines[0]
    return lines[0]


def files_under(folder):
    """Every file below folder (relative path -> bytes)."""
    found = {}
    for root, _, names in os.walk(folder):
        for name in names:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                found[os.path.relpath(path, folder)] = f.read()
    return found


# --- hes certify ----------------------------------------------------------------------------------

@pytest.mark.parametrize("limit_kb", [0, 16, 200])  # nothing fits; the summary fits; part of the step table
def test_certify_under_a_file_size_limit_exits_4_and_writes_nothing(hes_command, tmp_path, limit_kb):
    out = tmp_path / "cert"
    exit_4_one_line(run(hes_command, "certify", "--out", out, "--quiet", limit_kb=limit_kb))
    assert files_under(out) == {}


def test_certify_failed_write_keeps_the_older_certificate_and_its_run_together(hes_command, tmp_path):
    out = tmp_path / "cert"
    first = run(hes_command, "certify", "--out", out, "--quiet")
    assert first.returncode == 0, first.stderr
    before = files_under(out)
    assert sorted(before) == ["certificate.json", "report.html", "steps.csv", "summary.json"]
    # The step table (the largest file) no longer fits: nothing of the new run may appear.
    limit = (len(before["steps.csv"]) // 1024) - 8
    exit_4_one_line(run(hes_command, "certify", "--payload-fraction", "1", "--out", out, "--quiet", limit_kb=limit))
    assert files_under(out) == before
    # The certificate describes the summary beside it (the same run).
    cert = json.loads(before["certificate.json"])
    assert json.loads(before["summary.json"])["summary"]["co2_g"] > 0 and cert["weighted"]["co2_g_per_km"] > 0


def test_certificate_write_without_report_removes_an_older_report(tmp_path):
    c = hes.certify(record_steps=True)
    paths = c.write(tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["certificate.json", "report.html", "steps.csv", "summary.json"]
    assert paths == [str(tmp_path / "certificate.json"), str(tmp_path / "report.html")]
    assert json.loads((tmp_path / "certificate.json").read_text()) == c.document
    c.write(tmp_path, report=False)
    assert sorted(os.listdir(tmp_path)) == ["certificate.json", "steps.csv", "summary.json"]


# --- hes batch ------------------------------------------------------------------------------------

@pytest.fixture()
def runs_file(tmp_path):
    path = tmp_path / "runs.csv"
    path.write_text("run_id,payload_fraction\n" + "".join(f"r{i},{i / 10}\n" for i in range(11)))
    return path


@pytest.mark.parametrize("limit_kb", [0, 64])  # nothing fits; half of the 11 runs' Parquet file (~120 kB)
def test_hes_batch_under_a_file_size_limit_exits_4_with_one_line(hes_command, runs_file, tmp_path, limit_kb):
    pytest.importorskip("pyarrow")
    out = tmp_path / "out"
    line = exit_4_one_line(run(hes_command, "batch", runs_file, "--out", out, "--no-progress", limit_kb=limit_kb))
    assert "results.parquet" in line, line
    assert files_under(out) == {}  # no truncated file, no temporary


def test_results_csv_that_cannot_be_renamed_is_one_output_error(tmp_path):
    from hes import batch_cli

    frame = hes.batch([{"run_id": "a"}])
    (tmp_path / "results.csv").mkdir()  # the rename onto it fails (even for root)
    with pytest.raises(hes._core.OutputError) as e:
        batch_cli.write_results_csv(frame, str(tmp_path / "results.csv"))
    assert str(e.value).startswith(f'cannot write "{tmp_path / "results.csv"}" (') and "\n" not in str(e.value)
    assert os.listdir(tmp_path) == ["results.csv"]  # the temporary is gone


def test_hes_batch_failed_write_keeps_the_older_results(hes_command, runs_file, tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "out"
    assert run(hes_command, "batch", runs_file, "--out", out, "--no-progress").returncode == 0
    before = files_under(out)
    assert sorted(before) == ["results.csv", "results.parquet"]
    runs_file.write_text("run_id,payload_fraction,cda_m2\n" + "".join(f"r{i},{i / 10},5.0\n" for i in range(11)))
    exit_4_one_line(run(hes_command, "batch", runs_file, "--out", out, "--no-progress", limit_kb=0))
    assert files_under(out) == before


# --- hes vecto run --------------------------------------------------------------------------------

def test_vecto_run_writes_steps_before_the_summary_and_no_steps_removes_older_ones(hes_command, tmp_path):
    job = engineering_job(tmp_path / "job")
    out = tmp_path / "out"
    done = run(hes_command, "vecto", "run", job, "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr
    assert sorted(files_under(out)) == ["run.json", "steps/b.csv", "steps/city_a.csv", "summary.csv", "summary.parquet"]
    document = json.loads((out / "run.json").read_text())
    assert document["outputs"] == ["summary.csv", "summary.parquet", "steps/city_a.csv", "steps/b.csv", "run.json"]
    done = run(hes_command, "vecto", "run", job, "--out", out, "--quiet", "--no-steps")
    assert done.returncode == 0, done.stderr
    assert sorted(files_under(out)) == ["run.json", "summary.csv", "summary.parquet"]


def test_vecto_run_under_a_file_size_limit_exits_4_and_keeps_the_older_summary(hes_command, tmp_path):
    job = engineering_job(tmp_path / "job")
    out = tmp_path / "out"
    assert run(hes_command, "vecto", "run", job, "--out", out, "--quiet").returncode == 0
    before = files_under(out)
    exit_4_one_line(run(hes_command, "vecto", "run", job, "--out", out, "--quiet", limit_kb=0))
    assert files_under(out) == before


# --- hes.outputs ----------------------------------------------------------------------------------

def test_write_atomic_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "a.txt"
    outputs.write_text_atomic(target, "old\n")

    def failing(tmp):
        with open(tmp, "w") as f:
            f.write("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(hes._core.OutputError) as e:
        outputs.write_atomic(target, failing)
    assert str(e.value) == f'cannot write "{target}" (No space left on device)'
    assert target.read_text() == "old\n" and os.listdir(tmp_path) == ["a.txt"]
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())  # the usual permissions, not mkstemp's 0600


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


# --- the VECTO commands: all or nothing (hes.outputs.write_all) -----------------------------------

def fail_at_file(monkeypatch, n):
    """The n-th file a writer finishes (counted by its fsync) fails with a full disk, after its
    bytes went to the temporary: a failure part-way through a result."""
    calls = []
    real = outputs.fsync_path

    def fsync(path):
        calls.append(path)
        if len(calls) == n:
            raise OSError(28, "No space left on device")
        real(path)

    monkeypatch.setattr(outputs, "SYNC", True)
    monkeypatch.setattr(outputs, "fsync_path", fsync)
    return calls


def no_temporaries(folder):
    return [p for p in files_under(folder) if p.endswith(".tmp")] == []


@pytest.mark.parametrize("failing", [1, 3, 5])  # the first step table; summary.parquet; run.json (the last)
def test_vecto_run_failure_part_way_leaves_the_older_result_untouched(monkeypatch, tmp_path, failing):
    from hes.vecto import run as vrun

    job = engineering_job(tmp_path / "job")
    out = tmp_path / "out"
    vrun.run_job(job, out=out, workers=1)
    before = files_under(out)
    assert sorted(before) == ["run.json", "steps/b.csv", "steps/city_a.csv", "summary.csv", "summary.parquet"]
    newer = vrun.run_job(job, shift_strategy="hes", workers=1)  # another result than the first run
    fail_at_file(monkeypatch, failing)
    with pytest.raises(hes._core.OutputError) as e:
        vrun.write_outputs(newer, out)
    text = str(e.value)
    assert text.startswith(f'cannot write "{out}/') and text.endswith('" (No space left on device)') and ".tmp" not in text
    assert files_under(out) == before and no_temporaries(out)
    monkeypatch.undo()
    vrun.write_outputs(newer, out)  # the same write, when the disk does not fail, changes the folder
    assert files_under(out) != before


def test_vecto_run_no_steps_failure_keeps_the_older_step_tables(monkeypatch, tmp_path):
    from hes.vecto import run as vrun

    job = engineering_job(tmp_path / "job")
    out = tmp_path / "out"
    vrun.run_job(job, out=out, workers=1)
    before = files_under(out)
    summary_only = vrun.run_job(job, record_steps=False, workers=1)
    fail_at_file(monkeypatch, 3)  # run.json: the stale tables must not be gone before every file is written
    with pytest.raises(hes._core.OutputError):
        vrun.write_outputs(summary_only, out)
    assert files_under(out) == before


def test_vecto_run_into_a_new_folder_that_fails_leaves_no_folder_behind(monkeypatch, tmp_path):
    from hes.vecto import run as vrun

    job = engineering_job(tmp_path / "job")
    done = vrun.run_job(job, workers=1)
    fail_at_file(monkeypatch, 2)
    with pytest.raises(hes._core.OutputError):
        vrun.write_outputs(done, tmp_path / "out")
    assert not (tmp_path / "out" / "steps").exists() and files_under(tmp_path / "out") == {}


def test_mission_compare_report_is_written_all_or_nothing(monkeypatch, tmp_path):
    from hes.vecto import mission_compare
    from hes.vecto import run as vrun

    job = engineering_job(tmp_path / "job")
    job_run = vrun.run_job(job, workers=1)
    comparison = mission_compare.MissionComparison(job.name, "x.vsum", "3.0.1", [], [], [], job_run)
    out = tmp_path / "out"
    written = mission_compare.write_report(comparison, out)
    before = files_under(out)
    assert sorted(before) == ["missions_comparison.csv", "missions_comparison.json", "missions_comparison.md", "run.json",
                              "steps/b.csv", "steps/city_a.csv", "summary.csv", "summary.parquet"]
    assert sorted(os.path.relpath(p, out) for p in written) == sorted(before)
    for failing in range(1, 9):  # whichever of the 8 files fails, the folder keeps its older content
        (tmp_path / "job" / "b.vdri").touch()
        newer = vrun.run_job(job, shift_strategy="hes", workers=1)
        fail_at_file(monkeypatch, failing)
        with pytest.raises(hes._core.OutputError):
            mission_compare.write_report(mission_compare.MissionComparison(job.name, "y.vsum", "3.0.1", [], [], [], newer), out)
        assert files_under(out) == before and no_temporaries(out), failing
        monkeypatch.undo()


def test_vmod_compare_report_is_written_all_or_nothing_and_never_over_an_input(monkeypatch, tmp_path):
    from hes.vecto import compare

    out = tmp_path / "out"
    compare.write_report(compare.Comparison("a.vecto", "3.0.1", [], []), out, plots=False)
    before = files_under(out)
    assert sorted(before) == ["comparison.json", "comparison.md"]
    fail_at_file(monkeypatch, 2)  # comparison.md, after comparison.json's temporary was written
    with pytest.raises(hes._core.OutputError) as e:
        compare.write_report(compare.Comparison("b.vecto", "2.2", [], []), out, plots=False)
    assert str(e.value) == f'cannot write "{out / "comparison.md"}" (No space left on device)'
    assert files_under(out) == before and no_temporaries(out)
    monkeypatch.undo()
    # A job whose vehicle file is called comparison.json, with --out in its folder: refused, nothing written.
    vehicle = tmp_path / "job" / "comparison.json"
    vehicle.parent.mkdir()
    vehicle.write_text("{}")
    with pytest.raises(hes.InputError) as e:
        compare.write_report(compare.Comparison("c.vecto", "3.0.1", [], [], [str(vehicle)]), vehicle.parent, plots=False)
    assert e.value.field == "--out" and "is an input of this run" in e.value.reason
    assert files_under(vehicle.parent) == {"comparison.json": b"{}"}


def test_vecto_import_failure_part_way_leaves_the_older_files(monkeypatch, tmp_path, hes_command):
    from test_vecto_bad_input import DECLARATION
    from test_vecto_files import small_job

    if not DECLARATION.is_dir():
        pytest.skip(f"VECTO declaration folder not found at {DECLARATION}")
    from hes.vecto import load_job, write_imported

    job = small_job(tmp_path / "job")
    out = tmp_path / "out"
    runs = load_job(job, DECLARATION)
    assert len(runs) >= 4
    write_imported(runs, out)
    before = files_under(out)
    assert len(before) == len(runs)
    for r in runs:  # other files than the first import
        r.vehicle["name"] += " (second import)"
    fail_at_file(monkeypatch, len(runs) - 1)  # the files before it are written to their temporaries
    with pytest.raises(hes._core.OutputError):
        write_imported(runs, out)
    assert files_under(out) == before and no_temporaries(out)
    monkeypatch.undo()
    # The command line under a file-size limit of 5 KiB, which the first files fit and the last
    # not (written file by file, the last would be left truncated): exit 4, one line, the older
    # files kept as they were.
    sizes = sorted(len(b) for b in before.values())
    assert sizes[0] <= 5120 < sizes[-1], sizes
    os.unlink(out / sorted(before)[0])
    before = files_under(out)
    exit_4_one_line(run(hes_command, "vecto", "import", job, "--declaration", DECLARATION, "--out", out, limit_kb=5))
    assert files_under(out) == before
