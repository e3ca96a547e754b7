"""Golden outputs: the SHA-256 of summary.json and steps.csv for a matrix of vehicles x model
presets x cycles, so a reorganisation of the core can show it changed no bit.

    python tools/make_golden.py cycles   # (re)write the derived test cycles in tests/golden/cycles/
    python tools/make_golden.py hashes   # (re)write tests/golden/hashes.json from the current build

Only run `hashes` when a change is a deliberate model fix, and name the fix in the commit and
in docs/model.md. tests/python/test_golden.py checks the hashes.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import pathlib
import re
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]
GOLDEN = REPO / "tests" / "golden"
CYCLES = GOLDEN / "cycles"
VECTO = REPO.parent / "shared" / "reference" / "vecto"
VECTO_JOB = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"

VEHICLES = ("default", "small", "vecto_40t")
# vecto preset; vehicles without axles keep the paper's rolling resistance (they have no per-axle data).
MODELS = ("paper", "vecto")
CYCLE_NAMES = ("demo", "imposed_gears", "altitude", "variable_step")


def _demo_rows():
    import hes

    rows = []
    for line in hes.default_cycle_text().splitlines():
        if not line or line.startswith("#") or line.startswith("time_s"):
            continue
        t, v, g, p = line.split(",")
        rows.append((float(t), float(v), float(g), p))
    return rows


def write_cycles() -> None:
    """Derived from the demonstration cycle: its gears as imposed by a run of the default truck,
    a hilly altitude profile, and an irregular time step. Deterministic."""
    import hes

    CYCLES.mkdir(parents=True, exist_ok=True)
    rows = _demo_rows()
    gears = hes.simulate().steps["gear"].tolist()  # gear over step k -> sample k+1
    header = "# Derived from cycles/hes_demo_3phase.csv by tools/make_golden.py for the golden-output tests.\n"
    with open(CYCLES / "imposed_gears.csv", "w") as f:
        f.write(header + "time_s,speed_kmh,grade_percent,phase,gear\n")
        for k, (t, v, g, p) in enumerate(rows):
            gear = gears[k] if k < len(gears) else gears[-1]
            f.write(f"{t:g},{v:g},{g:g},{p},{gear}\n")
    with open(CYCLES / "altitude.csv", "w") as f:
        f.write(header + "time_s,speed_kmh,altitude_m,phase\n")
        s = 0.0
        for k, (t, v, g, p) in enumerate(rows):
            if k:
                s += 0.5 * (rows[k - 1][1] + v) / 3.6 * (t - rows[k - 1][0])
            z = 40 * math.sin(s / 900) + 12 * math.sin(s / 230)  # at most ~9 % grade
            f.write(f"{t:g},{v:g},{z:.3f},{p}\n")
    with open(CYCLES / "variable_step.csv", "w") as f:
        f.write(header + "time_s,speed_kmh,grade_percent,phase\n")
        for k, (t, v, g, p) in enumerate(rows):
            if k % 7 == 3 or (k % 11 == 5 and k % 2):  # drop some samples: steps of 1, 2 and 3 s
                continue
            f.write(f"{t:g},{v:g},{g:g},{p}\n")


def _vecto_vehicle_text() -> str | None:
    if not VECTO_JOB.exists():
        return None
    from hes.vecto import load_job

    for run in load_job(VECTO_JOB, VECTO / "declaration"):
        if run.mission == "LongHaul" and run.loading == "reference":
            text = json.dumps(run.vehicle, sort_keys=True)
            # The importer records where it read each file: make that independent of where the
            # checkout and its ../shared lie (CI clones elsewhere), so only the data is hashed.
            for folder in sorted({str(VECTO), os.path.abspath(VECTO), os.path.realpath(VECTO)}, key=len, reverse=True):
                text = text.replace(folder, "<shared>/reference/vecto")
            return text
    raise RuntimeError("40 t job has no LongHaul reference run")


def cases():
    """(name, vehicle, cycle, model, options) for every case; vehicle None = embedded default."""
    vecto_text = _vecto_vehicle_text()
    for vehicle in VEHICLES:
        if vehicle == "vecto_40t" and vecto_text is None:
            continue
        v = {"default": None, "small": "tests/data/small_vehicle.json", "vecto_40t": vecto_text}[vehicle]
        for model in MODELS:
            options = {"rolling_resistance": "paper"} if model == "vecto" and vehicle != "vecto_40t" else {}
            for cycle in CYCLE_NAMES:
                c = None if cycle == "demo" else f"tests/golden/cycles/{cycle}.csv"
                yield f"{vehicle}/{model}/{cycle}", v, c, model, options


def digest(vehicle, cycle, model, options) -> dict:
    """SHA-256 of the two result files as hes.Result.write writes them (run from the repo root)."""
    import hes

    r = hes.simulate(vehicle, cycle, model=model, model_options=options)
    with tempfile.TemporaryDirectory() as d:
        r.write(d)
        return {name: hashlib.sha256(without_build(name, (pathlib.Path(d) / name).read_bytes())).hexdigest()
                for name in ("summary.json", "steps.csv")}


def without_build(name: str, data: bytes) -> bytes:
    """summary.json without the tool's build_id and compiler: the build id changes with every source
    edit by design (it is a digest of the source), so the golden hashes cover the numbers and the
    rest of the document, not the build that made them."""
    if name != "summary.json":
        return data
    return re.sub(rb',\n    "(build_id|compiler)": "[^"\n]*"', b"", data, count=2)


def write_hashes() -> None:
    os.chdir(REPO)
    out = {name: digest(v, c, m, o) for name, v, c, m, o in cases()}
    (GOLDEN / "hashes.json").write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"{len(out)} cases written to {GOLDEN / 'hashes.json'}")


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    if what == "cycles":
        write_cycles()
    elif what == "hashes":
        write_hashes()
    else:
        sys.exit(__doc__)
