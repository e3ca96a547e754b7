import os
import pathlib
import shutil
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def data_dir():
    return DATA


def _command(name):
    here = pathlib.Path(sys.executable).parent / name
    found = os.environ.get(name.upper()) or (str(here) if here.exists() else shutil.which(name))
    if not found:
        pytest.fail(f"{name} not found: run scripts/setup.sh (it installs both command lines into .venv/bin)")
    return found


@pytest.fixture(scope="session")
def hes_command():
    return _command("hes")


@pytest.fixture(scope="session")
def hes_cli_command():
    return _command("hes_cli")


def assert_one_line_error(done, path, where):
    """A command that refused a bad input file: exit 2 and one stderr line naming the file and `where`."""
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hes: error: " + str(path)) and where in lines[0], done.stderr
