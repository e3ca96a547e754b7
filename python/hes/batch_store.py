"""Parquet output of hes.batch that survives an interrupted batch.

Rows are written as they finish, each group as one complete Parquet file in `<out>.parts/`
(an interrupted batch loses at most the rows not yet written, never the file). At the end the
whole batch is written to `<out>` (through a temporary file, fsync'ed, and a rename:
hes.outputs.write_atomic; a failure is OutputError and leaves the older file) and the parts are
removed. A new batch with the same `out` reads `<out>` and any parts left behind, and takes
every row with status "ok" as done, by its `run_key`.
"""
from __future__ import annotations

import os
import shutil
import uuid

import pandas as pd

from . import _core
from .outputs import write_atomic

# Columns that belong to the run as asked now, not to a stored result.
_RUN_COLUMNS = ("run_id", "vehicle", "cycle", "payload_fraction", "passengers", "model", "cda_m2",
                "rolling_resistance_coefficient", "final_drive_ratio", "status", "error")
# Columns worked out afresh for each run (its identity and the digests of its inputs).
_ROW_COLUMNS = ("run_key", "vehicle_sha256", "cycle_sha256")
_TEXTS = ("vehicle_name", "fuel")  # the text columns of a result; every other one is a number


def _pyarrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        _core.raise_input_error("out", "writing Parquet needs pyarrow (pip install pyarrow)")
    return pyarrow


def _table(frame: pd.DataFrame):
    pa = _pyarrow()
    return pa.Table.from_pandas(frame, preserve_index=False)


class Store:
    def __init__(self, out):
        self.path = os.fspath(out)
        self.parts = self.path + ".parts"
        _pyarrow()
        parent = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(parent):
            _core.raise_input_error("out", f'directory "{parent}" does not exist')
        if os.path.isdir(self.path):
            _core.raise_input_error("out", f'"{self.path}" is a directory; give a file name such as results.parquet')

    def _read(self, path: str) -> pd.DataFrame:
        import pyarrow.parquet as pq

        try:
            frame = pq.read_table(path).to_pandas()
        except Exception as e:  # noqa: BLE001 - any unreadable file is one clear input error
            _core.raise_input_error("out", f'"{path}" is not a readable Parquet file ({str(e).splitlines()[0]})')
        if "run_key" not in frame.columns or "status" not in frame.columns:
            _core.raise_input_error("out", f'"{path}" was not written by hes.batch (no run_key/status columns)')
        return frame

    def done(self) -> dict:
        """run_key -> (names, values, texts, warnings) of the stored summary columns of each finished
        run. A file without the `warnings` column (an older hes) counts as not done."""
        frames = []
        if os.path.exists(self.path):
            frames.append(self._read(self.path))
        if os.path.isdir(self.parts):
            for name in sorted(os.listdir(self.parts)):
                if name.endswith(".parquet"):
                    frames.append(self._read(os.path.join(self.parts, name)))
        found = {}
        for frame in frames:
            if "warnings" not in frame.columns:  # written before the batch kept warnings: run again
                continue
            ok = frame[frame["status"] == "ok"]
            names = tuple(c for c in ok.columns if c not in _RUN_COLUMNS and c not in _ROW_COLUMNS and c not in _TEXTS
                          and c != "warnings")
            # Numbers as float64 (NaN where none), as the result table turns fresh ones into.
            numbers = ok[list(names)].astype("float64").to_numpy().tolist() if names else [[]] * len(ok)
            texts = list(zip(*(ok[c].astype(object).where(ok[c].notna(), None).tolist() if c in ok.columns
                               else [None] * len(ok) for c in _TEXTS)))
            warnings = [[] if w is None else [str(x) for x in w] for w in ok["warnings"].tolist()]
            for key, values, pair, warned in zip(ok["run_key"], numbers, texts, warnings):
                found[key] = (names, values, pair, warned)
        return found

    def write_part(self, frame: pd.DataFrame) -> None:
        import pyarrow.parquet as pq

        try:
            os.makedirs(self.parts, exist_ok=True)
        except OSError as e:
            raise _core.OutputError(f'cannot write "{self.parts}" ({e.strerror or e})') from None
        name = os.path.join(self.parts, f"part-{uuid.uuid4().hex}.parquet")
        table = _table(frame)
        write_atomic(name, lambda tmp: pq.write_table(table, tmp))

    def finish(self, frame: pd.DataFrame) -> None:
        import pyarrow.parquet as pq

        table = _table(frame)
        write_atomic(self.path, lambda tmp: pq.write_table(table, tmp, row_group_size=10000))
        shutil.rmtree(self.parts, ignore_errors=True)
