"""Golden outputs: summary.json and steps.csv of every case in tools/make_golden.py hash to the
values recorded in tests/golden/hashes.json. A reorganisation of the core must keep every bit;
a deliberate model fix regenerates them (`python tools/make_golden.py hashes`) and says so in
its commit and in docs/model.md."""
import json
import sys

import pytest

from conftest import REPO

sys.path.insert(0, str(REPO / "tools"))
import make_golden  # noqa: E402

EXPECTED = json.loads((REPO / "tests" / "golden" / "hashes.json").read_text())
CASES = {name: (v, c, m, o) for name, v, c, m, o in make_golden.cases()}


def test_every_golden_case_is_run_or_its_reference_is_absent():
    missing = set(EXPECTED) - set(CASES)
    assert all(name.startswith("vecto_40t/") for name in missing), missing
    if make_golden.VECTO_JOB.exists():
        assert not missing
    assert set(CASES) <= set(EXPECTED), "cases without a recorded hash: run tools/make_golden.py hashes"


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_outputs_are_bit_identical(name, monkeypatch):
    monkeypatch.chdir(REPO)  # the cycle paths recorded in summary.json are relative to the repo
    assert make_golden.digest(*CASES[name]) == EXPECTED[name]
