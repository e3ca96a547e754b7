"""`hes validate CASES --out DIR`: simulate measured tests and compare (python/hes/validation.py).
Writes DIR/validation.md, validation.json, validation.csv, correlation.png and series_<id>.png.
Exit status 0 when every case ran, 1 when some failed (listed in the report), 2 for bad input."""
from __future__ import annotations

import os
import sys

from .batch_runs import BACKENDS


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("validate", help="compare simulated CO2 (and engine series) with measured tests",
                              description="Simulate each case of a cases file (CSV or JSON) and compare with its "
                                          "measured CO2 g/km and, where given, its measured engine speed and torque.")
    p.add_argument("cases", help="cases file: id, vehicle, cycle, measured_co2_g_per_km[, measured_series, group, ...]")
    p.add_argument("--out", required=True, help="directory for validation.md/.json/.csv and the plots")
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: the usable cores)")
    p.add_argument("--backend", choices=BACKENDS, default="threads", help="batch backend (default threads)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (with --backend dask)")
    p.add_argument("--no-plots", action="store_true", help="skip correlation.png and the series plots")


def main(args) -> int:
    from . import _core
    from .validation import validate

    if args.workers is not None and args.workers < 1:
        _core.raise_input_error("--workers", f"must be >= 1, got {args.workers}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        _core.raise_input_error("--out", f'"{args.out}" exists and is not a directory')
    v = validate(args.cases, workers=args.workers, backend=args.backend, scheduler=args.scheduler)
    v.write(args.out, plots=not args.no_plots)
    for row in v.table[v.table["status"] != "ok"].itertuples(index=False):
        sys.stderr.write(f"hes validate: case {row.id}: {row.error}\n")
    mae = "n/a" if v.mae_percent is None else f"{v.mae_percent:.2f} %"
    r2 = "n/a" if v.r2 is None else f"{v.r2:.4f}"
    r2i = "n/a" if v.r2_identity is None else f"{v.r2_identity:.4f}"
    for note in v.notes:
        sys.stdout.write(f"note: {note}\n")
    sys.stdout.write(f"{v.cases_ok} cases ok, {v.cases_failed} failed; MAE {mae}; R^2 {r2} (squared Pearson, "
                     f"as the paper's Fig. 12); R^2 about the 1:1 line {r2i}; wrote {os.path.join(args.out, 'validation.md')}\n")
    return 1 if v.cases_failed else 0
