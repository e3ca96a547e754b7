"""The Python API: hand inputs to the C++ core, wrap its results. No model code lives here."""
from __future__ import annotations

import functools
import hashlib
import json
import numbers
import os
import stat
import threading
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd

from . import _core

# Column dtypes from the C++ step-column table (hes/fields.hpp): "float", "int" or "phase".
_COLUMN_KINDS = dict(zip(_core.STEP_COLUMNS, _core.STEP_COLUMN_KINDS))


def default_vehicle_text() -> str:
    """The embedded default vehicle (JSON text)."""
    return _core.default_vehicle_json().decode()


def default_cycle_text() -> str:
    """The embedded demonstration cycle (CSV text); not the regulatory K-WHVC trace."""
    return _core.default_cycle_csv().decode()


MAX_INPUT_BYTES = _core.MAX_INPUT_BYTES  # 64 MiB, the C++ readers' limit (docs/robustness.md)


def _read(path: os.PathLike | str, role: str) -> bytes:
    if os.fspath(path) in ("", b""):  # as hes run and hes_cli: a given path is a path (docs/robustness.md)
        _core.raise_input_error(f"{role} file", "empty path")
    shown = path_label(path)
    try:
        # Opened without blocking, as the C++ reader opens: a FIFO with no writer must not hang the
        # open (it then reads as empty); reads block again so a pipe that is written is read to its end.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        if stat.S_ISDIR(os.fstat(fd).st_mode):
            os.close(fd)
            data = None
        else:
            with os.fdopen(fd, "rb") as f:
                os.set_blocking(fd, True)
                data = f.read(MAX_INPUT_BYTES + 1)  # never more: /dev/zero must not fill the memory
    except (OSError, ValueError) as e:  # ValueError: a NUL byte in the path
        _core.raise_input_error(f"{role} file", f'cannot open "{shown}" ({getattr(e, "strerror", None) or e})')
    if data is None:  # worded as the C++ reader words it
        _core.raise_input_error(f"{role} file", f'"{shown}" is a directory')
    if len(data) > MAX_INPUT_BYTES:
        _core.raise_input_error(f"{role} file", f'"{shown}" is larger than the input limit of {MAX_INPUT_BYTES >> 20} MiB')
    return data


def path_label(path: os.PathLike | str | bytes) -> str:
    """A path as the text its input record and messages carry: its bytes read as UTF-8, any that are
    not UTF-8 as U+FFFD (as summary.json writes them; a str with surrogates cannot reach the core)."""
    return os.fsencode(os.fspath(path)).decode("utf-8", "replace")


def is_json_text(value: Any) -> bool:
    """Whether a str given as a vehicle is JSON text rather than a path: it starts with "{" and ends
    with "}" (surrounding blanks aside) and no file of that name exists. A path object is always a path."""
    if not isinstance(value, str):
        return False
    text = value.strip()
    return text.startswith("{") and text.endswith("}") and not os.path.exists(value)


@functools.lru_cache(maxsize=1)
def _default_vehicle() -> tuple[_core.Vehicle, tuple[str, str, str]]:
    """The embedded vehicle, validated once (a _core.Vehicle is immutable from Python)."""
    text = _core.default_vehicle_json()
    return _core.load_vehicle_json(text.decode()), ("vehicle", "embedded:" + _core.default_vehicle_name(),
                                                    _core.sha256_hex(text))


@functools.lru_cache(maxsize=1)
def _default_cycle() -> tuple[_core.Cycle, tuple[str, str, str]]:
    """The embedded demonstration cycle, parsed once (a _core.Cycle is immutable from Python)."""
    text = _core.default_cycle_csv()
    return _core.parse_cycle_csv(text.decode(), "cycle"), ("cycle", "embedded:" + _core.default_cycle_name(),
                                                           _core.sha256_hex(text))


def vehicle_input(vehicle: Any = None) -> tuple[bytes, str]:
    """The bytes of a vehicle given as None (the embedded default), a mapping, JSON text or a path,
    and the source label its input record carries. One place for every front end."""
    if vehicle is None:
        return _core.default_vehicle_json(), "embedded:" + _core.default_vehicle_name()
    if isinstance(vehicle, Mapping):
        return json.dumps(dict(vehicle)).encode(), "python:dict"
    if is_json_text(vehicle):
        return vehicle.encode("utf-8", errors="surrogateescape"), "python:json"
    if isinstance(vehicle, (str, os.PathLike)):
        return _read(vehicle, "vehicle"), path_label(vehicle)
    _core.raise_input_error("vehicle", f"must be a path, a JSON string or a dict, got {type(vehicle).__name__}")


def load_vehicle(vehicle: Any = None) -> tuple[_core.Vehicle, tuple[str, str, str]]:
    """Vehicle from None (embedded default), a path, a JSON string or a dict; validated in C++.

    Returns the vehicle and its input record (role, source, sha256).
    """
    if vehicle is None:
        return _default_vehicle()
    if isinstance(vehicle, dict):
        # A dict loaded before and unchanged since (compared with a snapshot of it, in C++: about a
        # tenth of the cost of its digest) is that vehicle again, with its digest.
        known = _DICT_SNAPSHOTS.get(id(vehicle))
        if known is not None and known[0] is not None and _core.same_vehicle_dict(vehicle, known[0]):
            return known[1], ("vehicle", "python:dict", known[2])
        # Converted to a C++ JSON document directly: no JSON text in between. The digest is that of
        # the document's CBOR form (keys sorted), so the same content gives the same digest.
        document, digest = _core.vehicle_dict_document(vehicle)
        loaded = _remembered(("dict", digest), lambda: _core.load_vehicle_document(document))
        # A snapshot once the dict came twice with one content (a dict edited before every call
        # would pay for one each time and never use it). None: a type the comparison does not take.
        snapshot = _core.vehicle_dict_snapshot(vehicle) if known is not None and known[2] == digest else None
        _bounded_put(_DICT_SNAPSHOTS, id(vehicle), (snapshot, loaded, digest), 16)
        return loaded, ("vehicle", "python:dict", digest)
    is_path = isinstance(vehicle, (str, os.PathLike)) and not is_json_text(vehicle)
    if is_path:
        known = _settled_digest(vehicle)
        if known is not None and ("bytes", known) in _LOADED_VEHICLES:
            return _LOADED_VEHICLES[("bytes", known)], ("vehicle", path_label(vehicle), known)
        before = _file_state(vehicle)
    text, source = vehicle_input(vehicle)
    digest = _core.sha256_hex(text)
    if is_path:
        _remember_digest(vehicle, before, digest)
    # The bytes as they are: the C++ reader checks the encoding (docs/robustness.md, rule 7).
    return _remembered(("bytes", digest), lambda: _core.load_vehicle_json(text)), ("vehicle", source, digest)


# A vehicle file's digest is kept with the file system's record of the file (device, inode, size,
# modification and status-change times): a loop over one file then neither reads nor hashes it again.
# Every write to a file sets its status-change time, so a changed file is read anew. An entry is made
# only when the file was unchanged during the read and both its times were at least _SETTLED_NS
# before it (git's rule for "racy" files): a write within the clock tick of the read could otherwise
# leave the times as they were.
_SETTLED_NS = 2_000_000_000
_FILE_DIGESTS: dict = {}  # path (bytes) -> (file state, digest), oldest first


def _file_state(path) -> tuple | None:
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def _settled_digest(path) -> str | None:
    try:
        key = os.fsencode(os.fspath(path))
    except (TypeError, ValueError):
        return None
    entry = _FILE_DIGESTS.get(key)
    if entry is None:
        return None
    state = _file_state(path)
    return entry[1] if state is not None and state == entry[0] else None


def _remember_digest(path, before, digest: str) -> None:
    if before is None or _file_state(path) != before:
        return
    if max(before[3], before[4]) > time.time_ns() - _SETTLED_NS:
        return
    _bounded_put(_FILE_DIGESTS, os.fsencode(os.fspath(path)), (before, digest), 256)


_CACHE_LOCK = threading.Lock()


def _bounded_put(cache: dict, key, value, limit: int) -> None:
    """cache[key] = value, the oldest entry dropped first at `limit`. Under a lock: hes.simulate is
    called from many threads at once, and between two threads' "oldest" lookup and pop the
    dictionary may change (a KeyError, or "dictionary changed size during iteration")."""
    with _CACHE_LOCK:
        if key not in cache and len(cache) >= limit:
            cache.pop(next(iter(cache)), None)
        cache[key] = value


def _remembered(key: tuple[str, str], load):
    """The vehicle loaded from the content with this digest (a _core.Vehicle is immutable): a loop
    that simulates one file or dict many times validates it once. The digest is taken anew each
    call, so a file changed on disk or a dict changed in place is loaded anew. Failures are not
    kept: they raise each time."""
    found = _LOADED_VEHICLES.get(key)
    if found is None:
        found = load()
        _bounded_put(_LOADED_VEHICLES, key, found, 64)
    return found


_LOADED_VEHICLES: dict = {}  # ("bytes"|"dict", SHA-256) -> the vehicle loaded from that content (oldest first)
# id of a vehicle dict -> (snapshot or None, loaded vehicle, digest) of its content when last loaded. The id
# only picks the snapshot to compare with: the comparison decides, so a new dict that reuses a
# freed one's id is compared, never trusted.
_DICT_SNAPSHOTS: dict = {}


def load_cycle(cycle: Any = None) -> tuple[_core.Cycle, tuple[str, str, str]]:
    """Cycle from None (embedded demonstration cycle), a CSV path, a VECTO distance-based `.vdri`
    path, a DataFrame or a dict of columns (time_s, speed_kmh, optional grade_percent or
    altitude_m, optional phase), or a cycle loaded before."""
    if cycle is None:
        return _default_cycle()
    if isinstance(cycle, _core.Cycle):
        return cycle, ("cycle", "python:cycle", "")
    if isinstance(cycle, (str, os.PathLike)):
        text = _read(cycle, "cycle")
        # .vdri: VECTO's distance-based cycle (s, v, grad, stop; docs/vecto.md), else our CSV. The bytes
        # go to the core as read (it checks the encoding), the path as bytes (need not be UTF-8).
        return _core.parse_cycle_text(text, os.fsencode(cycle), "cycle"), (
            "cycle", path_label(cycle), _core.sha256_hex(text))
    if isinstance(cycle, (pd.DataFrame, Mapping)):
        columns = {k: cycle[k] for k in ("time_s", "speed_kmh", "grade_percent", "altitude_m", "phase", "gear") if k in cycle}
        for required in ("time_s", "speed_kmh"):
            if required not in columns:
                _core.raise_input_error(f"cycle.{required}", "column missing")

        def numbers(name):
            if name not in columns:
                return np.empty(0)
            try:
                return np.ascontiguousarray(columns[name], dtype=np.float64)
            except (TypeError, ValueError):
                _core.raise_input_error(f"cycle.{name}", "must hold numbers")
            except OverflowError:  # a Python int such as 10**400: an OverflowError escaped
                _core.raise_input_error(f"cycle.{name}", "holds a number beyond a double")

        arrays = {k: numbers(k) for k in ("time_s", "speed_kmh", "grade_percent", "altitude_m", "gear")}
        phase = np.asarray(columns["phase"], dtype=object).astype(str).tolist() if "phase" in columns else []
        built = _core.build_cycle(arrays["time_s"], arrays["speed_kmh"], arrays["grade_percent"], arrays["altitude_m"],
                                  phase, "cycle", arrays["gear"])
        # Digest of exactly what was simulated: each column's name and float64 bytes, then the phases.
        digest = hashlib.sha256()
        for name, values in arrays.items():
            digest.update(name.encode() + b"\0" + values.tobytes())
        digest.update("\0".join(phase).encode())
        kind = "dataframe" if isinstance(cycle, pd.DataFrame) else "dict"
        return built, ("cycle", f"python:{kind}", digest.hexdigest())
    _core.raise_input_error("cycle", f"must be a path, a DataFrame or a dict, got {type(cycle).__name__}")


@dataclass
class Result:
    """One simulation: the summary of the whole cycle, one per phase, and the per-step table.

    The float columns of `steps` share memory with the C++ step table (no copy): editing them in
    place also changes the steps.csv that `write` produces.
    """

    summary: dict
    phases: dict
    steps: pd.DataFrame | None
    document: dict = field(repr=False)  # everything summary.json holds (tool, inputs, options, vehicle)
    _output: Any = field(repr=False, default=None)

    @property
    def warnings(self) -> list[str]:
        """Suspicious-but-valid conditions of this run ("field: reason"), as summary.json's `warnings`."""
        return list(self.document.get("warnings", []))

    def write(self, out_dir: os.PathLike | str) -> None:
        """Writes summary.json and steps.csv exactly as `hes run` and `hes_cli` do."""
        self._output.write(os.fsencode(out_dir))  # the path's bytes: a folder name need not be UTF-8

    def summary_text(self) -> str:
        return self._output.summary_text()


try:  # pandas >= 2.3: a DataFrame straight from its blocks, no per-column inference or copy
    from pandas.api.internals import create_dataframe_from_blocks as _from_blocks
except ImportError:  # pragma: no cover - older pandas
    _from_blocks = None


def _float_runs(kinds) -> list[tuple[int, int]]:
    runs, i = [], 0
    while i < len(kinds):
        if kinds[i] != "float":
            i += 1
            continue
        j = i
        while j < len(kinds) and kinds[j] == "float":
            j += 1
        runs.append((i, j))
        i = j
    return runs


_KINDS = list(_core.STEP_COLUMN_KINDS)
_FLOAT_RUNS = _float_runs(_KINDS)
_INT_AT = np.array([i for i, k in enumerate(_KINDS) if k == "int"])
_PHASE_AT = np.array([i for i, k in enumerate(_KINDS) if k == "phase"])
_COLUMN_INDEX = pd.Index(list(_core.STEP_COLUMNS))


_PHASE_DTYPES: dict = {}  # phase names -> their CategoricalDtype (immutable, so shared by every frame)


def _phase_dtype(phase_names: list[str]) -> pd.CategoricalDtype:
    """The phase column's dtype. Building a CategoricalDtype validates and indexes its categories,
    about two thirds of the frame's cost on a K-WHVC run, so one is built per set of names."""
    key = tuple(phase_names)
    found = _PHASE_DTYPES.get(key)
    if found is None:
        if len(_PHASE_DTYPES) >= 256:
            _PHASE_DTYPES.clear()
        found = _PHASE_DTYPES[key] = pd.CategoricalDtype(phase_names)
    return found


def _steps_frame(array: np.ndarray, phase_names: list[str]) -> pd.DataFrame:
    """The step table as a DataFrame. The float columns are views of the C++ table (no copy); the
    integer columns and the phase (categorical) are converted."""
    if _from_blocks is not None:
        by_column = array.T  # (columns, steps), C-contiguous: the layout of a pandas block
        blocks = [(by_column[i:j], np.arange(i, j)) for i, j in _FLOAT_RUNS]
        blocks.append((by_column[_INT_AT].astype(np.int64), _INT_AT))
        for p in _PHASE_AT:
            codes = by_column[p].astype(np.int64)
            phase = (pd.Categorical.from_codes(codes, dtype=_phase_dtype(phase_names), validate=False)
                     if phase_names else pd.Categorical([None] * len(codes)))
            blocks.append((phase, np.array([p])))
        return _from_blocks(blocks, index=pd.RangeIndex(array.shape[0]), columns=_COLUMN_INDEX)
    columns = {}
    for i, name in enumerate(_core.STEP_COLUMNS):
        column = array[:, i]
        kind = _COLUMN_KINDS[name]
        if kind == "int":
            column = column.astype(np.int64)
        elif kind == "phase":
            codes = column.astype(np.int64)
            column = pd.Categorical.from_codes(codes, categories=phase_names) if phase_names else pd.Categorical([None] * len(codes))
        columns[name] = column
    return pd.DataFrame(columns, copy=False)


def _result(output) -> Result:
    document = output.summary_document()  # json.loads(output.summary_json()) without the text
    array = output.steps  # a view of the C++ table, one contiguous array per column
    steps = _steps_frame(array, list(output.phase_names)) if array.size else None
    return Result(summary=document["summary"], phases=document["phases"], steps=steps, document=document, _output=output)


def simulate(vehicle: Any = None, cycle: Any = None, *, payload_fraction: float | None = None,
             passengers: int | None = None, record_steps: bool = True,
             whtc_weights_outside_phases: tuple[float, float, float] | None = None, model: str = "paper",
             model_options: Mapping[str, Any] | None = None, whtc_weights: tuple | None = None,
             driver: str | None = None, shift_strategy: str | None = None, acceleration_limits: Any = None,
             strict: bool = False) -> Result:
    """Simulates `vehicle` over `cycle` (defaults: the embedded truck and demonstration cycle).

    payload_fraction and passengers override the vehicle file's loading; whtc_weights_outside_phases
    (urban, rural, motorway) weight the engine's WHTC correction factors for steps outside
    urban/rural/motorway phases; it is not the Table 2 phase weighting (hes.certify). whtc_weights
    is its deprecated old name.
    model is "paper" (the HES paper, default) or "vecto" (VECTO 3.0.1 parity); model_options
    override single options, e.g. {"fuel_map": "bilinear"} (docs/model.md lists them).
    driver: "trace" (follow a time trace) or "vecto" (VECTO's distance-based driver); default: trace
    on time cycles, vecto on distance cycles (.vdri).     acceleration_limits: the driver's limits on a distance cycle, a `.vacc` path or a dict
    {"speed_kmh": [...], "acc_mps2": [...], "dec_mps2": [...]} (default: declaration Truck.vacc).
    shift_strategy ("hes": the HES shift rules, default; "vecto": VECTO's polygons with traction
    interruption) is the model option of that name, over model_options.
    Bad input raises hes.InputError naming the field. The result's `warnings` list suspicious-but-valid
    input (docs/robustness.md); strict=True raises hes.InputError for the first instead.
    """
    _check_loading(payload_fraction, passengers)
    v, v_record = load_vehicle(vehicle)
    c, c_record = load_cycle(cycle)
    c, limits_record = _with_limits(c, acceleration_limits)
    model_options = _driver_options(model_options, driver, shift_strategy)
    if whtc_weights is not None:
        warnings.warn("hes.simulate(whtc_weights=...) is deprecated: use whtc_weights_outside_phases", DeprecationWarning, 2)
        whtc_weights_outside_phases = whtc_weights if whtc_weights_outside_phases is None else whtc_weights_outside_phases
    weights = tuple(whtc_weights_outside_phases) if whtc_weights_outside_phases is not None else (1 / 3, 1 / 3, 1 / 3)
    if len(weights) != 3:
        _core.raise_input_error("whtc_weights_outside_phases", "needs three weights: urban, rural, motorway")
    overrides = [(str(k), str(v).lower() if isinstance(v, bool) else str(v)) for k, v in (model_options or {}).items()]
    records = [v_record, c_record] + ([limits_record] if limits_record else [])
    output = _core.run_loaded(v, c, records, None if payload_fraction is None else float(payload_fraction),
                              None if passengers is None else float(passengers), bool(record_steps),
                              tuple(float(w) for w in weights), str(model), overrides)
    if strict:
        _core.check_strict(output)
    return _result(output)


def load_acceleration_limits(limits: Any) -> tuple[_core.AccelerationLimits, tuple[str, str, str]]:
    """The driver's acceleration limits from a `.vacc` path or a dict {"speed_kmh", "acc_mps2",
    "dec_mps2"} (lists of numbers); validated in C++. Returns them and their input record."""
    if isinstance(limits, _core.AccelerationLimits):
        return limits, ("acceleration_limits", limits.source, "")
    if isinstance(limits, Mapping):
        missing = [k for k in ("speed_kmh", "acc_mps2", "dec_mps2") if k not in limits]
        if missing:
            _core.raise_input_error(f"acceleration_limits.{missing[0]}", "missing (give speed_kmh, acc_mps2, dec_mps2)")
        unknown = [k for k in limits if k not in ("speed_kmh", "acc_mps2", "dec_mps2")]
        if unknown:
            _core.raise_input_error(f"acceleration_limits.{unknown[0]}", "unknown key (speed_kmh, acc_mps2, dec_mps2)")
        arrays = {}
        for k in ("speed_kmh", "acc_mps2", "dec_mps2"):
            try:
                arrays[k] = np.ascontiguousarray(limits[k], dtype=np.float64)
            except (TypeError, ValueError):
                _core.raise_input_error(f"acceleration_limits.{k}", "must hold numbers")
        built = _core.build_acceleration_limits(arrays["speed_kmh"], arrays["acc_mps2"], arrays["dec_mps2"], "acceleration_limits")
        digest = hashlib.sha256(b"".join(a.tobytes() for a in arrays.values())).hexdigest()
        return built, ("acceleration_limits", "python:dict", digest)
    if isinstance(limits, (str, os.PathLike)):
        text = _read(limits, "acceleration limits")
        return _core.parse_vacc(text.decode("utf-8", errors="replace"), os.fspath(limits)), (
            "acceleration_limits", os.fspath(limits), _core.sha256_hex(text))
    _core.raise_input_error("acceleration_limits", f"must be a .vacc path or a dict, got {type(limits).__name__}")


def _with_limits(cycle, limits):
    if limits is None:
        return cycle, None
    built, record = load_acceleration_limits(limits)
    return _core.with_acceleration_limits(cycle, built), record


def _driver_options(model_options, driver, shift_strategy) -> dict:
    """driver= and shift_strategy= as the model options of those names (the options table)."""
    options = dict(model_options or {})
    for key, value in (("driver", driver), ("shift_strategy", shift_strategy)):
        if value is None:
            continue
        if not isinstance(value, str):
            _core.raise_input_error(key, f"must be a string, got {type(value).__name__}")
        options[key] = value
    return options


def _check_loading(payload_fraction, passengers) -> None:
    """Loading overrides: the range rule and its message are C++'s (hes::check_loading, the one the
    command lines use); here only that a given value is a number (not a bool or a string)."""
    for name, value in (("payload_fraction", payload_fraction), ("passengers", passengers)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
            _core.raise_input_error(name, f"must be a number, got {type(value).__name__}")
    _core.check_loading(None if payload_fraction is None else float(payload_fraction),
                        None if passengers is None else float(passengers))


def _overrides(model_options) -> list[tuple[str, str]]:
    return [(str(k), str(v).lower() if isinstance(v, bool) else str(v)) for k, v in (model_options or {}).items()]


def _shift_override(shift_strategy) -> list[tuple[str, str]]:
    if shift_strategy is None:
        return []
    if not isinstance(shift_strategy, str):
        _core.raise_input_error("shift_strategy", f"must be hes or vecto, got {type(shift_strategy).__name__}")
    return [("shift_strategy", shift_strategy)]


def _weights(whtc_weights) -> tuple[float, float, float]:
    weights = tuple(whtc_weights) if whtc_weights is not None else (1 / 3, 1 / 3, 1 / 3)
    if len(weights) != 3:
        _core.raise_input_error("whtc_weights_outside_phases", "needs three weights: urban, rural, motorway")
    return tuple(float(w) for w in weights)


class PreparedVehicle:
    """A vehicle prepared once for many runs (hes.prepare): its maps inverted and triangulated, its
    options resolved. Immutable; .simulate and .simulate_many may run from any number of threads.

    A variant is a dict of any of payload_fraction, passengers, cda_m2,
    rolling_resistance_coefficient, final_drive_ratio; each equals the same change made in the
    vehicle file.
    """

    def __init__(self, prepared, vehicle_record, remake=None):
        self._prepared = prepared
        self._vehicle_record = vehicle_record
        self._remake = remake  # overrides -> the same vehicle prepared with them added
        self._by_shift_strategy = {}

    @property
    def vehicle(self) -> _core.Vehicle:
        return self._prepared.vehicle

    @property
    def model_options(self) -> dict:
        return dict(self._prepared.options)

    def simulate(self, cycle: Any = None, *, payload_fraction: float | None = None, passengers: int | None = None,
                 record_steps: bool = True, driver: str | None = None, shift_strategy: str | None = None,
                 acceleration_limits: Any = None, strict: bool = False, **variant) -> Result:
        """One run over `cycle` (default: the demonstration cycle), with an optional variant.
        driver, shift_strategy and acceleration_limits as in hes.simulate; strict=True raises
        hes.InputError when the run has warnings."""
        _check_loading(payload_fraction, passengers)
        prepared = self._with_shift_strategy(shift_strategy)
        c, c_record = load_cycle(cycle)
        c, _ = _with_limits(c, acceleration_limits)
        variant = dict(variant, payload_fraction=None if payload_fraction is None else float(payload_fraction),
                       passengers=None if passengers is None else float(passengers))  # numpy numbers too
        output = prepared.run(c, c_record, variant, bool(record_steps), _overrides(_driver_options(None, driver, None)))
        if strict:
            _core.check_strict(output)
        return _result(output)

    def _with_shift_strategy(self, shift_strategy):
        override = _shift_override(shift_strategy)
        if not override or self.model_options.get("shift_strategy") == shift_strategy or self._remake is None:
            if override and self._remake is None and self.model_options.get("shift_strategy") != shift_strategy:
                _core.raise_input_error("shift_strategy", "this prepared vehicle cannot be re-prepared; use hes.prepare(model_options=...)")
            return self._prepared
        if shift_strategy not in self._by_shift_strategy:  # prepared once per strategy (validates the name)
            self._by_shift_strategy[shift_strategy] = self._remake(override)
        return self._by_shift_strategy[shift_strategy]

    def simulate_many(self, cycles_or_cycle: Any = None, variants: list[Mapping[str, Any]] | None = None, *,
                      threads: int = 0, record_steps: bool = False) -> list[dict]:
        """Many runs on a C++ thread pool (threads=0: every core), with the GIL released.

        cycles_or_cycle: one cycle (path, DataFrame, dict or None) or a list of them. variants: None or
        a list of variant dicts. One cycle with n variants gives n runs; n cycles with no variant or
        one variant give n runs; n cycles with n variants pair them. Returns one summary document
        per run (the dict form of summary.json), in input order; results are bit-identical to
        serial runs.
        """
        items = cycles_or_cycle if isinstance(cycles_or_cycle, (list, tuple)) else [cycles_or_cycle]
        loaded = [load_cycle(c) for c in items]
        if not loaded:
            _core.raise_input_error("cycles", "no cycle given")
        variants = [] if variants is None else list(variants)
        for i, v in enumerate(variants):
            if not isinstance(v, Mapping):
                _core.raise_input_error(f"variants[{i}]", f"must be a dict, got {type(v).__name__}")
        texts = self._prepared.summaries_many([c for c, _ in loaded], [r for _, r in loaded], [dict(v) for v in variants],
                                              int(threads), bool(record_steps))
        return [json.loads(t) for t in texts]


def prepare(vehicle: Any = None, *, model: str = "paper", model_options: Mapping[str, Any] | None = None,
            whtc_weights_outside_phases: tuple[float, float, float] | None = None,
            whtc_weights: tuple | None = None) -> PreparedVehicle:
    """Prepares `vehicle` (None: the embedded truck; a path, JSON string or dict) once for many runs.
    whtc_weights_outside_phases as in hes.simulate (whtc_weights: its deprecated old name)."""
    if whtc_weights is not None:
        warnings.warn("hes.prepare(whtc_weights=...) is deprecated: use whtc_weights_outside_phases", DeprecationWarning, 2)
        whtc_weights_outside_phases = whtc_weights if whtc_weights_outside_phases is None else whtc_weights_outside_phases
    v, v_record = load_vehicle(vehicle)
    weights, overrides = _weights(whtc_weights_outside_phases), _overrides(model_options)
    return PreparedVehicle(_core.prepare(v, v_record, weights, str(model), overrides), v_record,
                           lambda extra: _core.prepare(v, v_record, weights, str(model), overrides + extra))
