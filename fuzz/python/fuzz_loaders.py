"""atheris harnesses for the Python loaders (run by scripts/fuzz.sh):

    python fuzz/python/fuzz_loaders.py native CORPUS_DIR... [-max_total_time=60]
    python fuzz/python/fuzz_loaders.py vecto  CORPUS_DIR... [-max_total_time=60]
    python fuzz/python/fuzz_loaders.py seeds  OUT_DIR   # seeds from ../shared/reference/vecto, when present

native: the first byte picks vehicle or cycle, the rest is written to a file that goes through the
API as a user's file does (hes.simulate(vehicle=path) / hes.load_cycle(path), i.e. hes.api's
reading and decoding, then the C++ parser and validator; a vehicle that loads is also simulated
over a short cycle). vecto: the first byte picks one of the VECTO file readers (.vveh/.veng/.vgbx
JSON, .vfld, .vmap, .vtlm, .vrlm, .vacc, .vdri, .vsum, .vmod) and the rest is that file.
The only allowed failures are hes.InputError with a one-line message naming a field and, for a
vehicle that passed validation, the core's DivergedError (docs/robustness.md rule 5; a finding too
with HES_FUZZ_STRICT=1); any other exception, a multi-line message or a crash is a finding (atheris
stops and writes the input).
"""
from __future__ import annotations

import os
import pathlib
import sys
import tempfile

import atheris

with atheris.instrument_imports(include=["hes"]):
    import hes
    from hes import api
    from hes.vecto import files as vfiles

NATIVE = ((".json", "vehicle"), (".csv", "cycle"))
VECTO = ((".vveh", vfiles.read_json), (".veng", vfiles.read_json), (".vgbx", vfiles.read_json),
         (".vfld", vfiles.read_vfld), (".vmap", vfiles.read_vmap), (".vtlm", vfiles.read_vtlm),
         (".vrlm", vfiles.read_vrlm), (".vacc", vfiles.read_vacc), (".vdri", vfiles.read_vdri),
         (".vsum", vfiles.read_vsum), (".vmod", vfiles.read_vmod))
# The input file of each execution lives in memory (tmpfs) where there is one: on this project's
# machine an open() of a file on the shared disk took ~3.5 ms of wall time (the CPU work of an
# execution is ~0.5 ms), so the harnesses waited on the disk most of the time (~250 exec/s
# instead of ~1,800). The file still goes through the API as a user's file does, and is removed
# after each execution (libFuzzer ends the process without running atexit handlers).
_SHM = "/dev/shm"
_DIR = _SHM if os.path.isdir(_SHM) and os.access(_SHM, os.W_OK) else tempfile.gettempdir()
_STEM = os.path.join(_DIR, f"hes-fuzz-{os.getpid()}-input")
SHORT = {"time_s": [0.0, 1.0, 2.0, 3.0], "speed_kmh": [0.0, 3.6, 7.2, 7.2]}
SHORT_CYCLE = api.load_cycle(SHORT)[0]  # built once: the same cycle every execution


STRICT = os.environ.get("HES_FUZZ_STRICT") == "1"


def _check(e: Exception) -> None:
    text = str(e)
    if isinstance(e, hes._core.DivergedError) and not STRICT and "\n" not in text:
        return
    if not isinstance(e, hes.InputError) or "\n" in text or not e.field or not e.reason:
        raise e


def native(data: bytes) -> None:
    if not data:
        return
    suffix, role = NATIVE[data[0] % len(NATIVE)]
    path = _STEM + suffix
    with open(path, "wb") as f:
        f.write(data[1:])
    try:
        if role == "vehicle":
            hes.simulate(path, SHORT_CYCLE)
        else:
            api.load_cycle(path)
    except Exception as e:  # noqa: BLE001 - anything but InputError is a finding
        _check(e)
    finally:
        os.unlink(path)


def vecto(data: bytes) -> None:
    if not data:
        return
    suffix, reader = VECTO[data[0] % len(VECTO)]
    path = _STEM + suffix
    with open(path, "wb") as f:
        f.write(data[1:])
    try:
        reader(path)
    except Exception as e:  # noqa: BLE001
        _check(e)
    finally:
        os.unlink(path)


SEED_BYTES = 4096  # a reference file longer than this seeds with its first lines only (see seeds)


def seeds(out: pathlib.Path) -> int:
    """Seeds for `vecto` from the VECTO reference files (../shared, never copied into the repo).

    A long table (a .vmap of 1,500 lines, a .vdri of a whole mission) seeds with its header and
    first rows, cut at a line end within SEED_BYTES: the readers go through the same code per row,
    and a mutated 64 KB file costs the pure-Python reader ~15x the time of a 4 KB one, so the
    harness ran ~50 exec/s instead of hundreds (docs/robustness.md, exec counts)."""
    shared = pathlib.Path(__file__).resolve().parents[3] / "shared" / "reference" / "vecto"
    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for i, (suffix, _) in enumerate(VECTO):
        for p in sorted(shared.rglob("*" + suffix))[:3] if shared.is_dir() else []:
            data = p.read_bytes()
            if len(data) > SEED_BYTES:
                cut = data.rfind(b"\n", 0, SEED_BYTES)
                if suffix in (".vveh", ".veng", ".vgbx") or cut < 0:
                    continue  # a JSON file cut short is only a syntax error: the small ones seed it
                data = data[:cut + 1]
            (out / f"{suffix[1:]}_{n}").write_bytes(bytes([i]) + data)
            n += 1
    return n


if __name__ == "__main__":
    mode = sys.argv.pop(1) if len(sys.argv) > 1 else ""
    if mode == "seeds":
        print(f"{seeds(pathlib.Path(sys.argv[1]))} seeds from the VECTO reference files")
        sys.exit(0)
    if mode not in ("native", "vecto"):
        sys.exit(__doc__)
    atheris.Setup(sys.argv, native if mode == "native" else vecto)
    atheris.Fuzz()
