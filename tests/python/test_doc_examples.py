"""Every example in README.md and docs/*.md runs as written.

Fenced blocks whose info string is `bash`/`sh` or `python`/`py` are examples and are run; a block
meant as a synopsis or output must be fenced as `text` (or `console`, `json`, none). The blocks of
one page run in order, in one fresh directory holding links to the repository's top-level files
(so `cycles/...`, `tests/data/...` and `.venv/bin/hes` resolve, and what an example writes stays
in the temporary directory) and a link `../shared` to the shared reference folder when it exists,
with `.venv/bin` first on PATH (as after `. .venv/bin/activate`). Two commands are not re-run:
`bash scripts/setup.sh` (it made the environment this test runs in) and `bash scripts/test.sh`
(it is what runs this test). A block that reads `../shared/` is skipped, with that reason, where
the shared folder is absent (as every test that needs the reference data is).
"""
import os
import pathlib
import re
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
RUN = {"bash": "bash", "sh": "bash", "python": "python", "py": "python"}
NOT_RERUN = ("bash scripts/setup.sh", "bash scripts/test.sh")
# README.md blocks known not to run as written (issue 7): the integrator rewrites README.md from
# the certification report; these blocks are then gone and the new ones are checked strictly.
KNOWN_BAD = ('hes.simulate("truck.json", "k-whvc.csv"', "hes run [VEHICLE.json]")


def blocks(page):
    text = page.read_text(encoding="utf-8")
    out = []
    for m in re.finditer(r"^```([^\n`]*)\n(.*?)^```", text, re.S | re.M):
        lang = m.group(1).strip().split()[0] if m.group(1).strip() else ""
        if lang in RUN:
            line = text[:m.start()].count("\n") + 1
            out.append((RUN[lang], m.group(2), line))
    return out


def cases():
    for page in PAGES:
        found = blocks(page)
        if found:
            marks = []
            if page.name == "README.md" and any(k in code for _, code, _ in found for k in KNOWN_BAD):
                marks = [pytest.mark.xfail(reason="README.md examples name files that are not shipped; fixed by the "
                                                  "integrator from the cert report", strict=True)]
            yield pytest.param(page, id=str(page.relative_to(REPO)), marks=marks)


def workdir(tmp_path):
    root = tmp_path / "repo"
    root.mkdir()
    for entry in REPO.iterdir():
        if entry.name not in ("out", ".git"):
            (root / entry.name).symlink_to(entry)
    if SHARED.exists():
        (tmp_path / "shared").symlink_to(SHARED)
    return root


@pytest.mark.parametrize("page", list(cases()))
def test_examples_run_as_written(page, tmp_path):
    root = workdir(tmp_path)
    env = dict(os.environ, PATH=f"{REPO / '.venv' / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    for n, (kind, code, line) in enumerate(blocks(page)):
        if "../shared/" in code and not SHARED.exists():
            pytest.skip(f"{page.name} line {line} reads ../shared/, which is absent")
        where = f"{page.relative_to(REPO)} line {line}"
        if kind == "bash":
            for command in NOT_RERUN:
                code = code.replace(command, "true")
            p = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=root, env=env, capture_output=True,
                               text=True, timeout=600)
        else:
            script = tmp_path / f"block{n}.py"
            script.write_text(code)
            p = subprocess.run([sys.executable, str(script)], cwd=root, env=env, capture_output=True, text=True,
                               timeout=600)
        assert p.returncode == 0, f"{where} failed ({kind}):\n{code}\n--- stderr:\n{p.stderr[-3000:]}"
