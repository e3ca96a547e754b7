"""`hes vecto run` (every mission and loading of a VECTO job, .vsum-like outputs) and
`hes vecto compare --missions` (those runs against a VECTO results folder, from its .vsum)."""
from __future__ import annotations

import sys


def add_parser(vecto_subparsers) -> None:
    p = vecto_subparsers.add_parser(
        "run", help="simulate every mission and loading of a VECTO job (declaration) or its cycles (engineering mode)")
    p.add_argument("job", help="VECTO job file (.vecto)")
    p.add_argument("--declaration", default=None,
                   help="VECTO declaration folder (segment table, mission cycles, aux tables); default $HES_VECTO_DECLARATION")
    p.add_argument("--out", required=True, help="directory for summary.csv (.vsum-like), summary.parquet, steps/, run.json")
    p.add_argument("--missions", nargs="+", default=None, metavar="MISSION",
                   help="only these missions (declaration, e.g. LongHaul) or cycles (engineering mode, by file stem)")
    p.add_argument("--loadings", nargs="+", default=None, metavar="LOADING", help="only these loadings: empty, reference, full")
    add_common(p)
    p.add_argument("--no-steps", action="store_true", help="summary only: no per-step table per run")
    p.add_argument("--quiet", action="store_true", help="do not print the summary table")


def add_common(p) -> None:
    p.add_argument("--shift-strategy", choices=("hes", "vecto"), default=None,
                   help="gear shifting: vecto (VECTO's shift polygons and traction interruption, default) or hes (the HES rules)")
    p.add_argument("--workers", type=int, default=None, help="simulation threads (default: one per core, at most one per run)")
    p.add_argument("--allow-outside-refs", action="store_true",
                   help="follow file references that lead outside the job's folder and the declaration folder")


def add_compare_arguments(compare_parser) -> None:
    """The arguments `hes vecto compare --missions` adds to the existing compare subcommand."""
    compare_parser.add_argument("--missions", action="store_true",
                                help="run the job's missions with VECTO's driver and compare with the results "
                                     "folder's .vsum run by run (no .vmod needed)")
    if not any("--shift-strategy" in a.option_strings for a in compare_parser._actions):  # the .vmod compare may have it
        compare_parser.add_argument("--shift-strategy", choices=("hes", "vecto"), default=None,
                                    help="with --missions: gear shifting hes (default) or vecto")
    compare_parser.add_argument("--workers", type=int, default=None, help="with --missions: simulation threads")


def _warn(lines) -> None:
    for line in lines:
        sys.stderr.write(f"hes: warning: {line}\n")


def main(args) -> int:
    from . import files, run

    files.check_out_dir(args.out)
    job_run = run.run_job(args.job, args.declaration, out=args.out, missions=args.missions, loadings=args.loadings,
                          shift_strategy=args.shift_strategy, record_steps=not args.no_steps,
                          allow_outside_refs=args.allow_outside_refs, workers=args.workers)
    if not args.quiet:
        sys.stdout.write(run.summary_text(job_run))
    _warn(f"{name}: {w}" for name, lines in job_run.warnings.items() for w in lines)
    aborted = job_run.summary[job_run.summary["status"] != "Success"]
    for _, r in aborted.iterrows():
        sys.stderr.write(f"hes: error: run {r['run']} aborted: {r['error']}\n")
    return 3 if len(aborted) else 0


def compare_main(args) -> int:
    from . import files, mission_compare

    results = args.results_dir or args.results
    if not results:
        files.fail("RESULTS_DIR", "give VECTO's results folder (hes vecto compare JOB.vecto RESULTS_DIR --missions)")
    if args.shift_strategy not in (None, "hes", "vecto"):
        files.fail("--shift-strategy", f"with --missions: hes or vecto, got {files.show(args.shift_strategy)}")
    if args.out:
        files.check_out_dir(args.out)
    comparison = mission_compare.compare_missions(args.job, results, args.declaration, shift_strategy=args.shift_strategy,
                                                  allow_outside_refs=args.allow_outside_refs, workers=args.workers,
                                                  record_steps=bool(args.out))
    sys.stdout.write(comparison.table())
    if args.out:
        mission_compare.write_report(comparison, args.out)
    return 0
