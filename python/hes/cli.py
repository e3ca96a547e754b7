"""The `hes` command line. `hes run` takes the options of `hes_cli` and calls the same C++ run, so
the files and numbers are identical."""
from __future__ import annotations

import argparse
import os
import re
import sys

from . import _core


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message):  # one line and exit 2, like every other input error
        # argparse takes a value such as -1:1:1 (not a plain negative number) for an option and reports it missing.
        m = re.fullmatch(r"argument (--[\w-]+)(?:/[^:]*)?: expected one argument", message)
        if m:
            message += f" (a value that starts with '-' is written {m.group(1)}=VALUE)"
        sys.stderr.write(f"hes: error: {message}\n")
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    p = _OneLineParser(prog="hes", description="HES heavy-duty vehicle CO2 simulator")
    p.add_argument("--version", action="version", version=f"hes {_core.version()}")
    sub = p.add_subparsers(dest="command", parser_class=_OneLineParser)
    run = sub.add_parser("run", help="simulate one vehicle over one driving cycle")
    run.add_argument("vehicle", nargs="?", default=None, help="vehicle file (JSON); default: the embedded generic 6.3 l truck")
    run.add_argument("--cycle", default=None, help="cycle file (CSV, or a VECTO distance-based .vdri); default: the embedded demonstration cycle")
    run.add_argument("--out", default="", help="directory for summary.json and steps.csv")
    # As text, read by option_number (hes_cli's rule, hes::option_number), so that 2.5 or 1e9 reach the
    # C++ check (hes::check_loading) and get hes_cli's message, and 0x10 or 1_0 are refused by both.
    run.add_argument("--payload-fraction", default=None, help="payload as a fraction of the maximum (0..1)")
    run.add_argument("--passengers", default=None, help="number of passengers at 65 kg each (0..1000)")
    run.add_argument("--model", default="paper", help="model preset: paper (default) or vecto (VECTO 3.0.1 parity)")
    run.add_argument("--shift-strategy", default=None, metavar="NAME",
                     help="the model option shift_strategy: hes (the HES rules, default) or vecto (VECTO's polygons)")
    run.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                     help="model option over the preset (repeatable), e.g. fuel_map=bilinear")
    run.add_argument("--whtc-weights-outside-phases", nargs=3, default=[], metavar=("URBAN", "RURAL", "MOTORWAY"),
                     help="weights (sum 1) of the engine's WHTC correction factors for steps outside named "
                          "urban/rural/motorway phases (every step with --option whtc=weights); NOT the Table 2 phase weighting "
                          "(that is hes certify --factors)")
    run.add_argument("--whtc-weights", nargs=3, default=None, dest="whtc_weights_deprecated",
                     help=argparse.SUPPRESS)  # the old name, deprecated
    run.add_argument("--driver", default=None, choices=("trace", "vecto"),
                     help="trace: follow a time trace; vecto: VECTO's distance-based driver (default: by the cycle)")
    run.add_argument("--acceleration-limits", default=None, metavar="FILE.vacc",
                     help="the driver's acceleration limits on a .vdri cycle (default: declaration Truck.vacc)")
    run.add_argument("--no-steps", action="store_true", help="summary only: no per-step table")
    run.add_argument("--quiet", action="store_true", help="do not print the summary")
    run.add_argument("--strict", action="store_true",
                     help="treat warnings (suspicious but valid input, docs/robustness.md) as errors: exit 2, nothing written")
    vecto = sub.add_parser("vecto", help="VECTO files: import a job, compare with VECTO's results")
    vsub = vecto.add_subparsers(dest="vecto_command", parser_class=_OneLineParser)
    imp = vsub.add_parser("import", help="write a native vehicle file per mission and loading of a VECTO job")
    imp.add_argument("job", help="VECTO job file (.vecto)")
    imp.add_argument("--declaration", default=None,
                     help="VECTO declaration folder (segment table, wheels, aux tables); default $HES_VECTO_DECLARATION")
    imp.add_argument("--out", required=True, help="directory for the vehicle files")
    imp.add_argument("--allow-outside-refs", action="store_true",
                     help="follow file references that lead outside the job's folder and the declaration folder")
    cmp_ = vsub.add_parser("compare", help="simulate VECTO's runs (speed, grade, gears from .vmod) and compare")
    cmp_.add_argument("job", help="VECTO job file (.vecto)")
    cmp_.add_argument("results_dir", nargs="?", default=None, help="VECTO's results folder (or --results)")
    cmp_.add_argument("--results", default=None, help="folder with VECTO's .vsum and .vmod files for the job")
    cmp_.add_argument("--declaration", default=None, help="VECTO declaration folder; default $HES_VECTO_DECLARATION")
    cmp_.add_argument("--out", default="", help="directory for comparison.md, comparison.json and plots")
    cmp_.add_argument("--no-plots", action="store_true", help="skip the power and fuel plots")
    cmp_.add_argument("--shift-strategy", choices=("hes", "vecto", "both"), default=None,
                      help="own shifting: on VECTO's traces configuration 2's (hes, the default there; vecto; both); "
                           "with --missions the runs' (vecto, the default there; hes)")
    cmp_.add_argument("--allow-outside-refs", action="store_true",
                      help="follow file references that lead outside the job's folder and the declaration folder")
    from .vecto import run_cli as vecto_run  # hes vecto run, hes vecto compare --missions
    vecto_run.add_parser(vsub)
    vecto_run.add_compare_arguments(cmp_)
    for module in _command_modules().values():
        module.add_parser(sub)
    return p


def _command_modules():
    """Subcommands that live in their own modules: each has add_parser(subparsers) and main(args)."""
    from . import batch_cli, fleet, validation_cli, verify
    from .certification import cli as certify

    return {"fleet": fleet, "certify": certify, "batch": batch_cli, "validate": validation_cli, "verify": verify}


def _vecto(args) -> int:
    """Exit codes: 0 ok, 2 bad input (one line naming the VECTO file and field), 4 an output
    could not be written."""
    from . import vecto

    try:
        if args.vecto_command == "import":
            vecto.files.check_out_dir(args.out)  # before any work
            runs = vecto.load_job(args.job, args.declaration, allow_outside_refs=args.allow_outside_refs)
            for path, run in zip(vecto.write_imported(runs, args.out), runs):
                sys.stdout.write(f"{path}  class {run.hdv_class}, {run.mission}, {run.loading} loading "
                                 f"{run.payload_kg:.2f} kg\n")
            return 0
        if args.vecto_command == "run":
            return vecto.run_cli.main(args)
        if args.vecto_command == "compare" and args.missions:
            return vecto.run_cli.compare_main(args)
        if args.vecto_command == "compare":
            args.results = args.results or args.results_dir
            if not args.results:
                _core.raise_input_error("--results", "give VECTO's results folder (RESULTS_DIR or --results)")
            if args.out:
                vecto.files.check_out_dir(args.out)
            comparison = vecto.compare.compare(args.job, args.results, args.declaration,
                                               vecto.compare.CONFIGURATIONS_BY_SHIFT_STRATEGY[args.shift_strategy or "hes"],
                                               allow_outside_refs=args.allow_outside_refs)
            sys.stdout.write(comparison.table())
            if args.out:
                vecto.compare.write_report(comparison, args.out, plots=not args.no_plots)
            return 0
    except _core.OutputError:  # already one line naming the file (hes.outputs): exit 4 from main
        raise
    except OSError as e:  # writing an output failed (disk full, permissions): not bad input
        where = getattr(e, "filename", None) or args.out
        sys.stderr.write(f"hes: error: cannot write {vecto.files.show(where, 200)} ({e.strerror or e})\n")
        return 4
    _parser().parse_args(["vecto", "--help"])
    return 2


_DECIMAL = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


def option_number(text, field: str):
    """A number given on the command line (docs/robustness.md rule 1), read as hes_cli reads it
    (hes::option_number): a decimal number as in a cycle cell, spaces around it allowed, or
    nan/inf/infinity (which the field's range then refuses by name); anything else (0x10, 1_0,
    1,5) is bad input `<field>: not a decimal number: "<text>"`. None stays None (not given)."""
    if text is None or isinstance(text, (int, float)):
        return text
    s = text.strip(" \t")
    word = s.lstrip("+-").lower() if s[:1] in "+-" else s.lower()
    if word in ("nan", "inf", "infinity") and len(s) - len(word) <= 1:
        return float(s.lower().replace("infinity", "inf"))
    if len(s) > 40 or not _DECIMAL.fullmatch(s):
        _core.raise_input_error(field, f'not a decimal number: "{text}"')
    return float(s)


def _run(args) -> int:
    args.payload_fraction = option_number(args.payload_fraction, "payload_fraction")
    args.passengers = option_number(args.passengers, "passengers")
    _core.check_loading(args.payload_fraction, args.passengers)  # before any file is read, as hes_cli
    overrides = []
    for kv in args.option:
        key, eq, value = kv.partition("=")
        if not eq:
            _core.raise_input_error("option", f'must be KEY=VALUE, got "{kv}"')
        overrides.append((key, value))
    if args.driver is not None:
        overrides.append(("driver", args.driver))
    if args.shift_strategy is not None:  # the model option of that name, over any --option
        overrides.append(("shift_strategy", args.shift_strategy))
    whtc = [option_number(w, "whtc_weights") for w in args.whtc_weights_outside_phases]
    if args.whtc_weights_deprecated is not None:
        sys.stderr.write("hes: warning: --whtc-weights is deprecated, use --whtc-weights-outside-phases (it weights the "
                         "WHTC factors of steps outside named phases; the Table 2 phase weighting is hes certify)\n")
        whtc = whtc or [option_number(w, "whtc_weights") for w in args.whtc_weights_deprecated]
    out = _core.run_files(_path(args.vehicle), _path(args.cycle), args.payload_fraction, args.passengers, not args.no_steps,
                          args.model, overrides, whtc, _path(args.acceleration_limits))
    report_warnings(out.warnings, args.strict)
    if args.strict:
        _core.check_strict(out)
    if args.out:
        out.write(_path(args.out))
    if not args.quiet:
        try:
            sys.stdout.write(out.summary_text())
            _flush_stdout()
        except OSError as e:
            raise _StdoutError(e.errno, e.strerror) from None
    return 0


def _one_line(e, limit: int = 300) -> str:
    """An exception's text as one printable line of at most `limit` characters."""
    text = "".join(c if c.isprintable() else f"\\x{ord(c):02X}" if ord(c) < 256 else f"\\u{ord(c):04X}" for c in str(e))
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def _path(path):
    """A command-line path as the bytes the shell gave (a file name need not be UTF-8)."""
    return None if path is None else os.fsencode(path)


def report_warnings(warnings, strict: bool = False, prog: str = "hes") -> None:
    """One line on standard error per warning (docs/robustness.md, rule 9); with --strict the
    error line of check_strict stands for them."""
    if not strict:
        for w in warnings:
            sys.stderr.write(f"{prog}: warning: {w}\n")


class _StdoutError(OSError):
    """Standard output could not be written (exit 4)."""


def _flush_stdout() -> None:
    """Raises OSError when standard output cannot be written (a full device); after that, points
    the descriptor at /dev/null so the interpreter's own flush at exit cannot print a traceback."""
    import os

    try:
        sys.stdout.flush()
    except OSError:
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        raise


def main(argv: list[str] | None = None) -> int:
    """Exit codes (docs/robustness.md): 0 ok, 2 bad input, 3 internal error, 4 an output could not
    be written."""
    args = _parser().parse_args(argv)
    try:
        code = _command(args)
    except _core.InputError as e:
        sys.stderr.write(f"hes: error: {e}\n")
        code = 2
    except _core.OutputError as e:
        sys.stderr.write(f"hes: error: {e}\n")
        code = 4
    except _core.DivergedError as e:
        sys.stderr.write(f"hes: internal error: {e}\n")
        code = 3
    except RuntimeError as e:  # another failure inside the C++ core
        sys.stderr.write(f"hes: internal error: {_one_line(e)} (a bug: please report it with the inputs)\n")
        code = 3
    except (TypeError, ValueError, UnicodeError, KeyError, IndexError, AttributeError) as e:  # never a traceback
        sys.stderr.write(f"hes: internal error: {type(e).__name__}: {_one_line(e)} (a bug: please report it with the inputs)\n")
        code = 3
    except _StdoutError as e:
        sys.stderr.write(f"hes: error: cannot write standard output ({e.strerror or e})\n")
        return 4
    try:
        _flush_stdout()
    except OSError as e:
        sys.stderr.write(f"hes: error: cannot write standard output ({e.strerror or e})\n")
        return 4
    return code


def _command(args) -> int:
    if args.command == "run":
        return _run(args)
    if args.command == "vecto":
        return _vecto(args)
    modules = _command_modules()
    if args.command in modules:
        return modules[args.command].main(args)
    _parser().print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
