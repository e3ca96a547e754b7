"""`hes batch RUNS.csv --out DIR`: the runs of a CSV file through hes.batch, written to
DIR/results.parquet and DIR/results.csv. Rerunning with the same DIR skips the runs already done.

RUNS.csv has a header row naming any of the run keys (vehicle, cycle, run_id, payload_fraction,
passengers, model, cda_m2, rolling_resistance_coefficient, final_drive_ratio); an empty cell
means "as in the vehicle file" (an empty vehicle or cycle: the embedded default). Lines starting
with '#' are comments. Relative paths are relative to the RUNS file's folder.

Each run's warnings (suspicious but valid input, docs/robustness.md rule 9) are its `warnings`
(a JSON list in results.csv, a list of strings in results.parquet) and one line each on stderr
(`hes batch: run <run_id>: warning: <field>: <reason>`, the first 10, then a count).

Exit status: 0 when every run succeeded, 1 when some failed (each failure is a row of the
results and a line on stderr), 2 for a bad RUNS file or option (one line naming file, row, field;
a run_id given to two rows is one, naming both rows)
and, with --strict, when a run had warnings (that run is a failed row with the [strict] message).
"""
from __future__ import annotations

import csv
import io
import json
import os
import sys

from . import _core
from .api import _read
from .batch_runs import BACKENDS, RUN_KEYS, batch, normalise_runs

_MAX_ERRORS_SHOWN = 10


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("batch", help="simulate the runs of a CSV file (vehicle x cycle x parameters)",
                              description="Simulate the runs listed in RUNS.csv; write DIR/results.parquet and "
                                          "DIR/results.csv. A rerun with the same --out skips the runs already done.")
    p.add_argument("runs", help="CSV file, one run per row; columns: " + ", ".join(RUN_KEYS))
    p.add_argument("--out", required=True, help="directory for results.parquet and results.csv")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: the usable cores)")
    p.add_argument("--backend", choices=BACKENDS, default="threads",
                   help="threads (default, fastest measured), processes, or dask (a LocalCluster unless --scheduler)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://host:8786 (with --backend dask)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--strict", action="store_true",
                   help="treat warnings (suspicious but valid input, docs/robustness.md) as errors: such a run fails "
                        "with the [strict] message and the exit status is 2")


def read_runs_csv(path: str) -> list[dict]:
    """The rows of a RUNS file, checked for shape, with relative paths made relative to its folder.
    Errors name the file, the row (and its line) and the field."""
    try:
        # hes.simulate's reader: the size limit, no wait on a FIFO without a writer, its wording;
        # a UTF-8 byte-order mark (Excel's "CSV UTF-8") allowed as in a cycle file.
        text = _read(path, "runs").decode("utf-8-sig")
    except UnicodeDecodeError:
        _core.raise_input_error(f"{path}", "is not UTF-8 text")
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        _core.raise_input_error(f"{path}", "has no header row (expected columns such as vehicle,cycle,payload_fraction)")
    reader = csv.reader(io.StringIO("\n".join(line for _, line in lines)))
    rows = list(reader)
    header = [h.strip() for h in rows[0]]
    header_line = lines[0][0]
    for h in header:
        if h not in RUN_KEYS:
            _core.raise_input_error(f"{path} line {header_line} column {h!r}", "unknown column; known: " + ", ".join(RUN_KEYS))
    if len(set(header)) != len(header):
        _core.raise_input_error(f"{path} line {header_line}", "a column is named twice")
    if len(rows) == 1:
        _core.raise_input_error(f"{path}", "has a header but no runs")
    runs, where = [], []
    for (line_no, _), cells in zip(lines[1:], rows[1:]):
        if len(cells) != len(header):
            _core.raise_input_error(f"{path} row {len(runs) + 1} (line {line_no})",
                                    f"has {len(cells)} cells, the header has {len(header)}")
        runs.append({h: c.strip() for h, c in zip(header, cells)})
        where.append(line_no)
    base_dir = os.path.dirname(os.path.abspath(path))
    # Check every row's shape now, so a bad cell stops the batch before anything runs.
    normalise_runs(runs, base_dir=base_dir, field_of=lambda i, key: f"{path} row {i + 1} (line {where[i]}) {key}".rstrip(),
                   row_name=lambda i: f"row {i + 1} (line {where[i]})")
    return runs


def main(args) -> int:
    runs = read_runs_csv(args.runs)
    if args.workers is not None and args.workers < 1:
        _core.raise_input_error("--workers", f"must be >= 1, got {args.workers}")
    if args.scheduler and args.backend != "dask":
        _core.raise_input_error("--scheduler", "needs --backend dask")
    out = args.out
    if os.path.exists(out) and not os.path.isdir(out):
        _core.raise_input_error("--out", f'"{out}" exists and is not a directory')
    os.makedirs(out, exist_ok=True)
    frame = batch(runs, workers=args.workers, backend=args.backend, scheduler=args.scheduler,
                  out=os.path.join(out, "results.parquet"), progress=False if args.no_progress else None,
                  base_dir=os.path.dirname(os.path.abspath(args.runs)), strict=args.strict)
    csv_path = os.path.join(out, "results.csv")
    write_results_csv(frame, csv_path)
    warned = [(run_id, w) for run_id, ws in zip(frame["run_id"], frame["warnings"]) if ws for w in ws]
    for run_id, w in warned[:_MAX_ERRORS_SHOWN]:
        sys.stderr.write(f"hes batch: run {run_id}: warning: {w}\n")
    if len(warned) > _MAX_ERRORS_SHOWN:
        sys.stderr.write(f"hes batch: ... and {len(warned) - _MAX_ERRORS_SHOWN} more warnings (see {csv_path}, column "
                         "warnings)\n")
    failed = frame[frame["status"] != "ok"]
    for run_id, error in list(zip(failed["run_id"], failed["error"]))[:_MAX_ERRORS_SHOWN]:
        sys.stderr.write(f"hes batch: run {run_id}: {error}\n")
    if len(failed) > _MAX_ERRORS_SHOWN:
        sys.stderr.write(f"hes batch: ... and {len(failed) - _MAX_ERRORS_SHOWN} more failed runs (see {csv_path})\n")
    sys.stdout.write(f"{len(frame)} runs: {len(frame) - len(failed)} ok, {len(failed)} failed; "
                     f"{frame.attrs['runs_simulated']} simulated, {frame.attrs['runs_reused']} taken from the earlier "
                     f"results; wrote {os.path.join(out, 'results.parquet')} and {csv_path}\n")
    if frame.attrs["runs_refused_strict"]:
        return 2
    return 1 if len(failed) else 0


def write_results_csv(frame, path: str) -> None:
    """results.csv: the frame with each run's warnings as a JSON list (empty cell for a failed
    run), through a temporary file renamed after a checked write, flush and fsync."""
    table = frame.copy()
    table["warnings"] = [None if w is None else json.dumps(list(w), ensure_ascii=False) for w in frame["warnings"]]
    from .outputs import write_atomic

    write_atomic(path, lambda f: table.to_csv(f, index=False))
