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


def test_findings_are_kept():
    assert FINDINGS, "tests/data/fuzz holds the regression inputs of the fuzz findings"


@pytest.mark.parametrize("path", [p for p in FINDINGS if p.parent.name in ROLE], ids=lambda p: p.name)
def test_finding_is_a_one_line_input_error_everywhere(path, hes_command, hes_cli_command):
    role = ROLE[path.parent.name]
    with pytest.raises(hes.InputError) as e:
        hes.simulate(**{role: path})
    assert e.value.field == f"{role} file" or e.value.field.startswith(role), str(e.value)
    assert "\n" not in str(e.value)
    args = ["run", str(path)] if role == "vehicle" else ["run", "--cycle", str(path)]
    for command in (hes_command, hes_cli_command):
        p = subprocess.run([command, *args, "--quiet"], capture_output=True, text=True, timeout=60)
        assert p.returncode == 2, (command, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and str(e.value) in lines[0], (command, p.stderr)
