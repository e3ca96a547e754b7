"""The malformed-input corpus (docs/robustness.md): every case of tests/data/bad_cases.tsv runs
through `hes run` and `hes_cli run` (and, for a file, hes.simulate) and must give its exit code
and exactly its one-line message, the same from every front end. The inputs are written by
tools/make_bad_corpus.py; the expected messages are kept by hand in the manifest."""
import csv
import shlex
import subprocess

import pytest

import hes

from conftest import REPO

DATA = REPO / "tests" / "data"


def load_cases():
    with open(DATA / "bad_cases.tsv", newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader((line for line in f if not line.startswith("#")), delimiter="\t")]
    return rows


CASES = load_cases()


def case_args(case):
    args = ["run"]
    name = case["case"]
    if name != "-":
        path = DATA / ("warn" if name.startswith("warn/") else "bad") / name.removeprefix("warn/")
        assert path.exists(), path
        args += [path] if path.suffix == ".json" else ["--cycle", path]
    args += [a.replace("{data}", str(DATA)) for a in shlex.split(case["args"])]
    return args, (path if name != "-" else None)


def message(case):
    return case["message"].replace("{data}", str(DATA))


def test_the_corpus_has_at_least_80_cases_and_every_file_is_listed():
    assert len(CASES) >= 80
    listed = {c["case"] for c in CASES}
    on_disk = {p.name for p in (DATA / "bad").iterdir()}
    assert on_disk <= listed, sorted(on_disk - listed)


def run_hes_in_process(args, capsys):
    """`hes` in this process (hes.cli.main, what the console script calls): the Python start-up of
    a process per case would cost ~1 s each; the real `hes` process is run for a sample below."""
    from hes import cli

    capsys.readouterr()
    try:
        code = cli.main(list(map(str, args)))
    except SystemExit as e:  # argparse's own errors
        code = e.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", CASES, ids=[f'{c["case"]} {c["args"]}'.strip() for c in CASES])
def test_a_case_gives_its_exit_code_and_message_from_every_front_end(case, hes_command, hes_cli_command, capsys):
    args, path = case_args(case)
    code = int(case["exit"])
    sample = CASES.index(case) % 10 == 0  # every tenth case through a real `hes` process too
    for prog, command in (("hes", hes_command), ("hes_cli", hes_cli_command), ("hes", None)):
        if command is None:
            returncode, stderr = run_hes_in_process([*args, "--quiet"], capsys)
        elif prog == "hes" and not sample:
            continue
        else:
            p = subprocess.run([command, *map(str, args), "--quiet"], capture_output=True, timeout=120)
            returncode, stderr = p.returncode, p.stderr.decode("utf-8")  # must be UTF-8 (rule 7)
        assert returncode == code, (prog, returncode, stderr)
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in stderr, (prog, stderr)
        assert lines[0] == f"{prog}: error: {message(case)}", (prog, lines[0])
        assert len(lines[0]) <= 500 and lines[0].isprintable()
    if path is not None and not case["args"]:
        kwargs = {"vehicle": path} if path.suffix == ".json" else {"cycle": path}
        with pytest.raises(hes.InputError) as err:
            hes.simulate(**kwargs, record_steps=False)
        assert str(err.value) == message(case)
