"""`hes verify RESULT_DIR [--inputs DIR]`: re-runs a result from the inputs and options it recorded
and compares every number with the recorded one, to the last digit.

A result folder of `hes run`, `hes_cli run`, `hes.simulate(...).write()` or
`hes.prepare(...).simulate(...).write()` holds summary.json (and steps.csv); one of `hes certify`
also certificate.json. summary.json records the tool (version, build id, compiler), each input
(role, where it was read, SHA-256 of its bytes) and every option of the run; certificate.json
the certification options. The check:

1. each input is found (the recorded path, read from the current directory when relative; with
   --inputs DIR the file of that name, or of that relative path, in DIR, else any file in DIR with
   the recorded SHA-256) and its SHA-256 compared with the recorded one;
2. the run is repeated with those files and the recorded options, its files written to a
   temporary folder by the same writer;
3. every value of summary.json (and certificate.json) is compared as text, so 0.1 and
   0.10000000000000002 differ, and every cell of steps.csv.

Exit codes: 0 every number identical; 1 something differs (an input's SHA-256, a number, a missing
file; one line each, naming the input, or the field, or the steps.csv row and column); 2 bad input
(no result there, an unreadable or non-JSON summary, an input that cannot be found or was given
from Python rather than a file).
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from dataclasses import dataclass, field
from typing import Any

from . import _core, json_text

MAX_LINES = 25  # differences printed in full; the rest are counted
# Values that describe where or by what a result was made, not what it is: compared separately
# (inputs by their SHA-256, the tool as a note).
_PATH_KEYS = {"source"}
_TOOL_KEYS = ("version", "build_id", "compiler")


@dataclass
class Report:
    """What `verify` found. `differences` empty means every number matched."""

    kind: str                                  # "run" or "certify"
    inputs: list[dict] = field(default_factory=list)       # role, recorded source, used path, sha256s
    differences: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    compared: int = 0                          # values compared (JSON leaves + steps.csv cells)

    @property
    def ok(self) -> bool:
        return not self.differences


def _bad(field_: str, reason: str):
    _core.raise_input_error(field_, reason)


def _sha256_file(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _load_json(path: str, what: str) -> tuple[Any, Any]:
    """The document parsed twice: with Python numbers (to re-run) and with every number kept as
    its text (to compare to the last digit)."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        _bad(what, f'cannot read "{path}" ({e.strerror})')
    try:
        text = raw.decode("utf-8")
        return json_text.loads(text), json_text.loads(text, parse_float=str, parse_int=str, parse_constant=str)
    except json_text.DuplicateKey as e:  # which of the two would be "the recorded" number?
        _bad(what, f'"{path}": {e.key} appears twice in the same object')
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        _bad(what, f'"{path}" is not valid JSON ({e})')


class _Finder:
    """Finds each recorded input: by path, or in --inputs DIR by name, then by SHA-256."""

    def __init__(self, inputs_dir: str | None):
        self.inputs_dir = inputs_dir
        self._by_sha: dict[str, str] | None = None
        if inputs_dir is not None and not os.path.isdir(inputs_dir):
            _bad("--inputs", f'"{inputs_dir}" is not a directory')

    def _index(self) -> dict[str, str]:
        if self._by_sha is None:
            self._by_sha = {}
            for root, _, files in os.walk(self.inputs_dir):
                for name in sorted(files):
                    path = os.path.join(root, name)
                    try:
                        if os.path.getsize(path) <= 256 << 20:
                            self._by_sha.setdefault(_sha256_file(path), path)
                    except OSError:
                        continue
        return self._by_sha

    def find(self, record: dict) -> str | None:
        """The path of the input to re-run with; None for an embedded input."""
        role, source, sha = record.get("role", "?"), record.get("source"), record.get("sha256", "")
        if not isinstance(source, str) or not source:  # an edited record (null, a number, ""): nothing to look for
            _bad(f"inputs.{role}.source", "is not a file path, embedded:NAME or python:KIND, so the input cannot be found")
        if source.startswith("embedded:"):
            return None
        if source.startswith("python:"):
            if self.inputs_dir is not None and sha in self._index():
                return self._index()[sha]
            _bad(f"inputs.{role}", f"was given from Python ({source}), not read from a file, so it cannot be read again; "
                                   f"pass --inputs DIR with a file of SHA-256 {sha}")
        if self.inputs_dir is None:
            if os.path.isfile(source):
                return source
            lossy = _undecodable_name(source, sha)
            if lossy is not None:
                return lossy
            _bad(f"inputs.{role}", f'"{source}" not found (a relative path is read from the current directory; '
                                   f"pass --inputs DIR to read the inputs from elsewhere)")
        candidates = [] if os.path.isabs(source) else [os.path.join(self.inputs_dir, source)]
        candidates.append(os.path.join(self.inputs_dir, os.path.basename(source)))
        inside = os.path.realpath(self.inputs_dir)
        for c in candidates:
            # Only inside DIR: a recorded "../../etc/passwd" must not lead the look-up out of it.
            if os.path.isfile(c) and os.path.commonpath([inside, os.path.realpath(c)]) == inside:
                return c
        if sha in self._index():
            return self._index()[sha]
        _bad(f"inputs.{role}", f'no file "{os.path.basename(source)}" nor one of SHA-256 {sha} in "{self.inputs_dir}"')


def _undecodable_name(source: str, sha: str) -> str | None:
    """A recorded path whose file name was not UTF-8 is recorded with U+FFFD for each such byte
    (summary.json is UTF-8 text): the file in that folder whose name reads so and whose SHA-256
    is the recorded one, else None."""
    if "\ufffd" not in source:
        return None
    folder, name = os.path.split(source)
    try:
        entries = os.listdir(os.fsencode(folder or "."))
    except OSError:
        return None
    for entry in sorted(entries):
        if entry.decode("utf-8", "replace") == name:
            path = os.path.join(os.fsencode(folder or "."), entry)
            if os.path.isfile(path) and _sha256_file(path) == sha:
                return os.fsdecode(path)
    return None


def _check_inputs(records: list[dict], finder: _Finder, report: Report) -> dict[str, str | None]:
    """Finds each input, compares its SHA-256 with the recorded one; role -> path (None: embedded)."""
    paths: dict[str, str | None] = {}
    for rec in records:
        role = rec.get("role", "?")
        path = finder.find(rec)
        if path is None:
            name = str(rec["source"])[len("embedded:"):]
            text = _core.default_vehicle_json() if role == "vehicle" else _core.default_cycle_csv()
            current = hashlib.sha256(text).hexdigest()
            default_name = _core.default_vehicle_name() if role == "vehicle" else _core.default_cycle_name()
            used = f"embedded:{default_name}"
            if name != default_name:
                report.differences.append(f"input {role}: the result used the embedded {name}, this build embeds {default_name}")
        else:
            current = _sha256_file(path)
            used = path
        report.inputs.append({"role": role, "source": rec.get("source"), "used": used, "sha256": current,
                              "recorded_sha256": rec.get("sha256")})
        if current != rec.get("sha256"):
            report.differences.append(f'input {role}: "{used}" has SHA-256 {current}, the result recorded '
                                      f'{rec.get("sha256")} (recorded source "{rec.get("source")}")')
        paths[role] = path
    return paths


def _compare_json(recorded: Any, rerun: Any, where: str, file: str, report: Report) -> None:
    """Every leaf compared as text (numbers kept as their text by _load_json)."""
    if isinstance(recorded, dict) and isinstance(rerun, dict):
        for k in recorded:
            sub = f"{where}.{k}" if where else k
            if k not in rerun:
                report.differences.append(f"{file}: {sub}: recorded, but the re-run has no such field")
            elif k in _PATH_KEYS and isinstance(recorded[k], str):
                continue  # where an input was read; the inputs are compared by SHA-256
            else:
                _compare_json(recorded[k], rerun[k], sub, file, report)
        for k in rerun:
            if k not in recorded:
                report.differences.append(f"{file}: {where + '.' if where else ''}{k}: the re-run has this field, the result does not")
        return
    if isinstance(recorded, list) and isinstance(rerun, list):
        if len(recorded) != len(rerun):
            report.differences.append(f"{file}: {where}: {len(recorded)} items recorded, {len(rerun)} in the re-run")
        for i, (a, b) in enumerate(zip(recorded, rerun)):
            _compare_json(a, b, f"{where}[{i}]", file, report)
        return
    report.compared += 1
    if recorded != rerun or type(recorded) is not type(rerun):
        report.differences.append(f"{file}: {where}: recorded {_show(recorded)}, re-run {_show(rerun)}")


def _show(v: Any) -> str:
    return "null" if v is None else json.dumps(v) if isinstance(v, (dict, list, bool)) else str(v)


def _compare_tool(recorded: dict, rerun: dict, report: Report) -> None:
    rec, now = recorded.get("tool", {}), rerun.get("tool", {})
    for k in _TOOL_KEYS:
        if rec.get(k) != now.get(k):
            report.notes.append(f"tool.{k}: the result was made by {rec.get(k) or '(not recorded)'}, "
                                f"this re-run by {now.get(k)}")
    for k in _TOOL_KEYS:
        rec.pop(k, None), now.pop(k, None)


def _compare_steps(recorded_path: str, rerun_path: str, report: Report) -> None:
    have, want = os.path.exists(recorded_path), os.path.exists(rerun_path)
    if not have and not want:
        return
    if have != want:
        report.differences.append("steps.csv: " + ("in the result folder, but the recorded options write no step table"
                                                   if have else "missing from the result folder (the run recorded steps)"))
        return
    with open(recorded_path, encoding="utf-8", errors="replace", newline="") as f:
        rec = f.read().split("\n")
    with open(rerun_path, encoding="utf-8", newline="") as f:
        new = f.read().split("\n")
    header = new[0].split(",")
    if rec[0] != new[0]:
        report.differences.append(f"steps.csv: header differs: recorded {rec[0][:120]!r}, re-run {new[0][:120]!r}")
        return
    time_col = header.index("time_s") if "time_s" in header else None
    if len(rec) != len(new):
        report.differences.append(f"steps.csv: {len(rec) - 2} rows recorded, {len(new) - 2} in the re-run")
    for i, (a, b) in enumerate(zip(rec[1:], new[1:]), start=1):
        ca, cb = a.split(","), b.split(",")
        report.compared += len(cb)
        if a == b:
            continue
        if len(ca) != len(cb):
            report.differences.append(f"steps.csv row {i}: {len(ca)} fields recorded, {len(cb)} in the re-run")
            continue
        at = f" (time_s {cb[time_col]})" if time_col is not None else ""
        for name, x, y in zip(header, ca, cb):
            if x != y:
                report.differences.append(f"steps.csv row {i}{at}, column {name}: recorded {x}, re-run {y}")


def _rerun_run(doc: dict, paths: dict, out_dir: str) -> None:
    """hes run again with the recorded options: the C++ run of `hes run` and `hes_cli`, or a
    prepared vehicle's run when the result recorded a variant."""
    opts = doc.get("options") or _bad("summary.json", "has no options")
    try:
        model = [(str(k), str(v)) for k, v in opts["model"].items()]
        w = opts["whtc_weights_without_phase"]
        whtc = [float(w["urban"]), float(w["rural"]), float(w["motorway"])]
        pf, pax, steps = float(opts["payload_fraction"]), float(opts["passengers"]), bool(opts["record_steps"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        _bad("summary.json", f"options incomplete or malformed ({e!r}); cannot repeat the run")
    variant = opts.get("variant")
    if variant:
        from .api import prepare

        prepared = prepare(paths.get("vehicle"), model="paper", model_options=dict(model),
                           whtc_weights_outside_phases=tuple(whtc))
        prepared.simulate(paths.get("cycle"), payload_fraction=pf, passengers=pax, record_steps=steps,
                          **{k: float(v) for k, v in variant.items()}).write(out_dir)
        return
    as_bytes = {k: (None if v is None else os.fsencode(v)) for k, v in paths.items()}  # a file name need not be UTF-8
    _core.run_files(as_bytes.get("vehicle"), as_bytes.get("cycle"), pf, pax, steps, "paper", model, whtc).write(out_dir)


def _rerun_certify(cert: dict, paths: dict, out_dir: str) -> None:
    from . import cycles as _cycles
    from .certification import certify

    o = cert.get("options") or _bad("certificate.json", "has no options")
    try:
        boundaries = o.get("phase_boundaries_s")
        c = certify(paths.get("vehicle"), paths.get("cycle"), factors=o.get("factors"),
                    payload_fraction=o.get("payload_fraction"), passengers=o.get("passengers"),
                    road_loads=o.get("road_loads", "measured"),
                    phase_boundaries_s=tuple(boundaries) if boundaries is not None else None,
                    model=o.get("model", "paper"), model_options=o.get("model_options") or {},
                    record_steps=bool(o.get("record_steps", True)), real_road=bool(o.get("real_road", False)),
                    altitude_smoothing_m=o.get("altitude_smoothing_m") or _cycles.DEFAULT_ALTITUDE_SMOOTHING_M)
    except (TypeError, ValueError, AttributeError) as e:
        _bad("certificate.json", f"options malformed ({e!r}); cannot repeat the run")
    c.write(out_dir, report=False)


def verify(result_dir: os.PathLike | str, inputs_dir: os.PathLike | str | None = None) -> Report:
    """Re-runs the result in `result_dir` and compares; see the module text. Raises hes.InputError
    when the result cannot be re-run."""
    result_dir = os.fspath(result_dir)
    inputs_dir = None if inputs_dir is None else os.fspath(inputs_dir)
    if not os.path.isdir(result_dir):
        _bad("RESULT_DIR", f'"{result_dir}" is not a directory')
    certificate = os.path.join(result_dir, "certificate.json")
    summary = os.path.join(result_dir, "summary.json")
    kind = "certify" if os.path.exists(certificate) else "run"
    if kind == "run" and not os.path.exists(summary):
        _bad("RESULT_DIR", f'"{result_dir}" holds no summary.json or certificate.json')
    report = Report(kind=kind)
    finder = _Finder(inputs_dir)
    if kind == "certify":
        cert, cert_text = _load_json(certificate, "certificate.json")
        records = cert.get("inputs") if isinstance(cert, dict) else None
    else:
        doc, doc_text = _load_json(summary, "summary.json")
        records = doc.get("inputs") if isinstance(doc, dict) else None
    if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
        _bad(f"{'certificate' if kind == 'certify' else 'summary'}.json", "records no inputs")
    paths = _check_inputs(records, finder, report)
    changed = [r["role"] for r in report.inputs if r["sha256"] != r["recorded_sha256"]]
    with tempfile.TemporaryDirectory(prefix="hes-verify-") as tmp:
        try:
            if kind == "certify":
                _rerun_certify(cert, paths, tmp)
            else:
                _rerun_run(doc, paths, tmp)
        except _core.InputError as e:
            if not changed:
                raise
            # A changed input the re-run refuses: the result is not reproduced (exit 1, differs), and
            # the file's content is not echoed (a tampered record may point at any file).
            report.differences.append(f"the re-run with the changed input ({', '.join(changed)}) was refused as bad "
                                      f"input (field {e.field}); nothing else compared")
            return report
        if kind == "certify":
            _, new_cert = _load_json(os.path.join(tmp, "certificate.json"), "certificate.json (re-run)")
            _compare_tool(cert_text, new_cert, report)
            _compare_json(cert_text, new_cert, "", "certificate.json", report)
        if os.path.exists(summary):
            _, recorded = _load_json(summary, "summary.json")
            _, new = _load_json(os.path.join(tmp, "summary.json"), "summary.json (re-run)")
            _compare_tool(recorded, new, report)
            _compare_json(recorded, new, "", "summary.json", report)
        elif kind == "certify":
            report.differences.append("summary.json: missing from the result folder (hes certify writes it)")
        _compare_steps(os.path.join(result_dir, "steps.csv"), os.path.join(tmp, "steps.csv"), report)
    return report


def report_text(report: Report, result_dir: str) -> str:
    lines = []
    for rec in report.inputs:
        same = "same" if rec["sha256"] == rec["recorded_sha256"] else "DIFFERS"
        lines.append(f"  input {rec['role']:<7} {rec['used']}  sha256 {rec['sha256'][:16]}... ({same})")
    lines += [f"  note: {n}" for n in report.notes]
    shown = report.differences[:MAX_LINES]
    lines += [f"  differs: {d}" for d in shown]
    if len(report.differences) > len(shown):
        lines.append(f"  ... and {len(report.differences) - len(shown)} more differences")
    files = "certificate.json, summary.json, steps.csv" if report.kind == "certify" else "summary.json, steps.csv"
    if report.ok:
        lines.append(f"hes verify: {result_dir}: identical: every one of {report.compared} values ({files}) "
                     f"matches the re-run to the last digit")
    else:
        lines.append(f"hes verify: {result_dir}: DIFFERS: {len(report.differences)} differences")
    return "\n".join(lines) + "\n"


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "verify", help="re-run a result from its recorded inputs and options; compare every number",
        description="Re-runs the result in RESULT_DIR (of hes run, hes_cli run or hes certify) from the inputs and "
                    "options recorded in its summary.json / certificate.json and compares every number of "
                    "summary.json, steps.csv and certificate.json to the last digit. Exit 0: identical; 1: something "
                    "differs (each input whose SHA-256 differs, each field or steps.csv row and column is named); "
                    "2: bad input (no result there, an input not found).")
    p.add_argument("result_dir", metavar="RESULT_DIR", help="folder with summary.json (and steps.csv, certificate.json)")
    p.add_argument("--inputs", default=None, metavar="DIR",
                   help="read the inputs from DIR (by file name, else by SHA-256) instead of the recorded paths")


def main(args) -> int:
    report = verify(args.result_dir, args.inputs)
    sys.stdout.write(report_text(report, args.result_dir))
    return 0 if report.ok else 1
