"""Every input a fuzz harness found a problem with (tests/data/fuzz/<harness>/, docs/robustness.md)
stays a one-line input error from every front end: hes.simulate raises hes.InputError, `hes run`
and `hes_cli run` exit 2 with one line naming the file's field. scripts/fuzz.sh also replays them
as seeds of their harness."""
import subprocess

import pytest

import hes
from conftest import DATA

FINDINGS = sorted((DATA / "fuzz").glob("fuzz_*/*"))
ROLE = {"fuzz_vehicle_json": "vehicle", "fuzz_cycle_csv": "cycle"}
# What each finding's one line says now (after "hes: error: " / "hes_cli: error: ").
EXPECTED = {
    # The input rules (docs/robustness.md, rule 7) refuse a file with stray bytes before parsing it.
    "number_overflow_2e308.json": "vehicle file: is not valid UTF-8: byte 0x97 at line 1",
    "empty_key.json": '"": unknown field (an empty key)',
    "invalid_utf8_echoed.json": "vehicle file: is not valid UTF-8: byte 0xA8 at line 1",
    "invalid_utf8_header.csv": "cycle file: is not valid UTF-8: byte 0xA8 at line 1",
    "invalid_utf8_phase.csv": "cycle file: is not valid UTF-8: byte 0xA8 at line 3",
}


def test_findings_are_kept():
    assert FINDINGS, "tests/data/fuzz holds the regression inputs of the fuzz findings"
    assert {p.name for p in FINDINGS if p.parent.name in ROLE} == set(EXPECTED)


@pytest.mark.parametrize("path", [p for p in FINDINGS if p.parent.name in ROLE], ids=lambda p: p.name)
def test_finding_is_a_one_line_input_error_everywhere(path, hes_command, hes_cli_command):
    role = ROLE[path.parent.name]
    # hes.simulate reads a file's bytes and decodes them (invalid UTF-8 becomes U+FFFD), so a
    # finding about stray bytes may be a valid input there; it is never another exception.
    try:
        hes.simulate(**{role: path}, record_steps=False)
    except hes.InputError as e:
        assert "\n" not in str(e) and e.field and e.reason, str(e)
    args = ["run", str(path)] if role == "vehicle" else ["run", "--cycle", str(path)]
    for command, prog in ((hes_command, "hes"), (hes_cli_command, "hes_cli")):
        p = subprocess.run([command, *args, "--quiet"], capture_output=True, timeout=60)
        text = p.stderr.decode("utf-8")  # valid UTF-8: stray input bytes are shown as \xNN
        assert p.returncode == 2, (command, text)
        lines = text.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: {EXPECTED[path.name]}"), (command, text)


@pytest.mark.parametrize("mode", ["native", "vecto"])
def test_the_atheris_harnesses_replay_their_seeds_and_leave_no_input_file(mode, tmp_path):
    """The Python harnesses (fuzz/python/fuzz_loaders.py) run their seed corpus clean (-runs=0:
    each seed once, no mutation) and remove the per-execution input file they write to tmpfs."""
    import glob
    import sys

    from conftest import REPO

    pytest.importorskip("atheris")
    p = subprocess.Popen([sys.executable, str(REPO / "fuzz" / "python" / "fuzz_loaders.py"), mode, "-runs=0",
                          str(tmp_path), str(REPO / "fuzz" / "corpus" / f"py_{mode}")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, stderr = p.communicate(timeout=600)
    assert p.returncode == 0, stderr[-3000:]
    assert "INITED" in stderr and "Done" in stderr, stderr[-3000:]
    assert glob.glob(f"/dev/shm/hes-fuzz-{p.pid}-input*") == []  # this process's input file is gone
