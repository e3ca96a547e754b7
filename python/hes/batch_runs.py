"""Many runs: `hes.batch` (a list or table of vehicle x cycle runs) and `hes.sweep` (one vehicle and
cycle, a table of parameter values), on local threads, local processes or Dask distributed.

Each distinct vehicle file is read once per batch and, per model preset, loaded, validated and
prepared by the core (`hes.prepare`: its tables derived once) once per batch on threads, once
per worker process on the process and Dask backends; each distinct cycle is parsed once. The
overrides `cda_m2`, `rolling_resistance_coefficient` and `final_drive_ratio`, and the loading,
are variants of the prepared vehicle (the core gives the numbers of the same change made in the
vehicle file), so a sweep never re-parses the vehicle. The runs of a chunk are one call of the
core's simulate_many, which releases the GIL, so threads run in parallel.

The runs are handled as columns, so the serial Python around the pool does not grow with a
Python object per run: each distinct row (a row object given several times) is checked and
resolved once and the runs' key columns are its values taken per run; a chunk comes back as blocks (run indices, the core's float64 summary array), and the
result frame is scattered from those arrays (only each run's warnings list is an object).

A run that fails (a missing file, a vehicle the core rejects, a payload fraction outside [0, 1])
gives a row with status "error" and the one-line message; the batch goes on. Runs given in a form
that cannot describe a run at all (an unknown key, text where a number belongs) and two runs
with one run_id (a label of one result row) raise `hes.InputError` before anything runs.

With `out`, results are written to Parquet as they come, one complete part file per chunk in
`<out>.parts/`, then gathered into `out`; a later batch with the same `out` reads both and only
runs what is missing. A run is identified by `run_key`, a SHA-256 over the run's spec: the
content digests of its vehicle and cycle, its loading, model and overrides and the hes version
(not `run_id`, which is a label). Only runs with status "ok" count as done; failed runs are retried.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import os
import sys
import time
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import _core

try:  # parses the summary documents about 3.5x faster than json; the numbers are the same
    from orjson import loads as _loads
except ImportError:  # pragma: no cover - orjson is optional
    _loads = json.loads
from .api import _read, is_json_text, load_cycle, vehicle_input

OVERRIDE_KEYS = ("cda_m2", "rolling_resistance_coefficient", "final_drive_ratio")
RUN_KEYS = ("run_id", "vehicle", "cycle", "payload_fraction", "passengers", "model") + OVERRIDE_KEYS
BACKENDS = ("threads", "processes", "dask")
# Columns every result row has before the flattened summary. `warnings`: the run's list of
# warnings (summary.json's `warnings`, empty when none; None for a run that failed).
STATUS_COLUMNS = ("status", "error", "warnings", "run_key", "vehicle_sha256", "cycle_sha256")
# From the run's document "vehicle" section: the loading actually simulated.
VEHICLE_COLUMNS = ("vehicle_name", "fuel", "mass_kg", "payload_kg")
PROGRESS_MIN_RUNS = 200  # progress=None shows a bar only for batches at least this long, on a terminal

def _error(field: str, reason: str):
    _core.raise_input_error(field, reason)


def _missing(value: Any, nan_is_missing: bool = True) -> bool:
    """Whether a run key counts as not given: None or an empty text; NaN only in a DataFrame's row
    (pandas' mark of an empty cell). A NaN given in a run dict is a value, and refused as one: a
    NaN loading taken as "not given" would run the file's loading without a word."""
    if value is None:
        return True
    if nan_is_missing and isinstance(value, float) and math.isnan(value):
        return True
    return isinstance(value, str) and value.strip() == ""


# ----------------------------------------------------------------------------------------------
# Run specs: what the user gave, checked for shape; the values themselves are checked per run.

class _Spec:
    __slots__ = ("index", "run_id", "vehicle", "cycle", "payload_fraction", "passengers", "model", "overrides",
                 "given", "parsed")

    def __init__(self, index, run_id, vehicle, cycle, payload_fraction, passengers, model, overrides, given):
        self.index = index
        self.run_id = run_id
        self.vehicle = vehicle
        self.cycle = cycle
        self.payload_fraction = payload_fraction
        self.passengers = passengers
        self.model = model
        self.overrides = overrides  # tuple of (key, value) in OVERRIDE_KEYS order
        self.given = given  # the key columns of the result row
        self.parsed = None  # normalise_runs: the parsed row, shared by the specs of one row object


def _number(value, field: str) -> float:
    if isinstance(value, bool):
        _error(field, f"must be a number, got {value!r}")
    if isinstance(value, str):
        try:
            return float(value.strip())
        except ValueError:
            _error(field, f'must be a number, got "{value}"')
    try:
        return float(value)
    except (TypeError, ValueError):
        _error(field, f"must be a number, got {type(value).__name__}")


def _resolve(path, base_dir):
    path = os.fspath(path)
    if base_dir is not None and not os.path.isabs(path):
        return os.path.join(base_dir, path)
    return path


def _label(value, fallback):
    if value is None:
        return fallback
    if isinstance(value, (str, os.PathLike)):
        text = os.fspath(value)
        return "python:json" if is_json_text(value) else text
    return "python:" + ("dataframe" if isinstance(value, pd.DataFrame) else "dict")


_RUN_KEY_SET = frozenset(RUN_KEYS)


def _parse_row(i, row, base_dir, field_of, nan_is_missing=True, memo=None) -> tuple:
    """One run's row checked for shape: (vehicle, cycle, payload_fraction, passengers, model,
    overrides, run_id or None, the key columns of its result row with run_id None). `memo` keeps
    the checked vehicle and cycle of this batch by object (a sweep gives one to every row)."""
    if row.__class__ is not dict and not isinstance(row, Mapping):
        _error(field_of(i, ""), f"must be a mapping of run keys, got {type(row).__name__}")
    if not _RUN_KEY_SET.issuperset(row):
        unknown = [k for k in row if k not in _RUN_KEY_SET]
        _error(field_of(i, str(unknown[0])), "unknown run key; known: " + ", ".join(RUN_KEYS))
    get = dict.fromkeys(RUN_KEYS)
    for k, v in row.items():
        if v is None:
            continue
        if v.__class__ is float and v == v:  # most values of a sweep: a number, not NaN
            get[k] = v
        elif not _missing(v, nan_is_missing):
            get[k] = v
    memo = {} if memo is None else memo
    vehicle, vehicle_label = _checked_input(memo, "vehicle", get["vehicle"], i, base_dir, field_of)
    cycle, cycle_label = _checked_input(memo, "cycle", get["cycle"], i, base_dir, field_of)

    def number(key):
        value = get[key]
        kind = value.__class__
        if kind is float:
            return value
        if kind is int:
            return float(value)
        return _number(value, field_of(i, key))

    pf = None if get["payload_fraction"] is None else number("payload_fraction")
    pax = None if get["passengers"] is None else number("passengers")
    if pax is not None and float(pax).is_integer():  # the range is checked per run (hes::check_loading)
        pax = int(pax)
    elif pax is not None:  # not a whole number: a malformed run, refused up front with the rule's own reason
        try:
            _core.check_loading(None, pax)
        except _core.InputError as e:
            _error(field_of(i, "passengers"), e.reason)
    model = "paper" if get["model"] is None else get["model"]
    if not isinstance(model, str):
        _error(field_of(i, "model"), f"must be a preset name, got {type(model).__name__}")
    model = model.strip()
    overrides = tuple((k, number(k)) for k in OVERRIDE_KEYS if get[k] is not None)
    run_id = None if get["run_id"] is None else str(get["run_id"])
    given = {"run_id": None, "vehicle": vehicle_label, "cycle": cycle_label,
             "payload_fraction": pf, "passengers": pax, "model": model}
    by_key = dict(overrides)
    for k in OVERRIDE_KEYS:
        given[k] = by_key.get(k)
    return vehicle, cycle, pf, pax, model, overrides, run_id, given


def _checked_input(memo, role, value, i, base_dir, field_of):
    """A run's vehicle or cycle checked for type, a path resolved against base_dir, and its label
    in the result row; kept in memo by text or object (the rows keep the objects alive)."""
    key = (role, value) if value is None or value.__class__ is str else (role, id(value))
    found = memo.get(key)
    if found is not None:
        return found
    if role == "vehicle":
        if value is not None and not isinstance(value, (str, os.PathLike, Mapping)):
            _error(field_of(i, "vehicle"), f"must be a path, a JSON string or a dict, got {type(value).__name__}")
        checked = _resolve(value, base_dir) if isinstance(value, (str, os.PathLike)) and not is_json_text(value) else value
        label = _label(value, "embedded:" + _core.default_vehicle_name())
    else:
        if value is not None and not isinstance(value, (str, os.PathLike, Mapping, pd.DataFrame)):
            _error(field_of(i, "cycle"), f"must be a path, a DataFrame or a dict, got {type(value).__name__}")
        checked = _resolve(value, base_dir) if isinstance(value, (str, os.PathLike)) else value
        label = _label(value, "embedded:" + _core.default_cycle_name())
    found = memo[key] = (checked, label)
    return found


def _default_field(i, key):
    return f"runs[{i}].{key}" if key else f"runs[{i}]"


def _normalise(runs: Any, base_dir=None, field_of=None, row_name=None):
    """The runs in columns: (the distinct rows, each `_parse_row`'s result; each run's distinct
    row as an index array; each run's run_id, an object array). Rows are distinct objects of a
    list (a row object given several times, as in [run] * n, is checked once) or the rows of a
    DataFrame, checked in order of first appearance, so the first bad run is the one named.
    A run without run_id is labelled by its index; two runs with one label are refused, naming
    both (`row_name(j)`, default `field_of(j, "")`)."""
    field_of = field_of or _default_field
    from_frame = isinstance(runs, pd.DataFrame)
    if from_frame:  # each row its own: to_dict's values are those a user sees in the row (pd.NA as NaN, ...)
        distinct = list(enumerate(runs.to_dict("records")))
        group = np.arange(len(distinct), dtype=np.intp)
    elif isinstance(runs, Mapping):
        _error("runs", "must be a list of runs or a DataFrame, got a single mapping (use [run] or hes.sweep)")
    elif isinstance(runs, (str, bytes)) or not isinstance(runs, Iterable):
        _error("runs", f"must be a list of runs or a DataFrame, got {type(runs).__name__}")
    else:
        rows = list(runs)  # keeps every row alive, so ids are not reused
        seen: dict = {}
        group = np.fromiter((seen.setdefault(id(r), len(seen)) for r in rows), dtype=np.intp, count=len(rows))
        firsts = np.unique(group, return_index=True)[1] if rows else ()
        distinct = [(int(i), rows[i]) for i in firsts]
    memo: dict = {}
    parsed = [_parse_row(i, row, base_dir, field_of, from_frame, memo) for i, row in distinct]
    n = len(group)
    given = [p[6] for p in parsed]
    if all(g is None for g in given):
        run_ids = np.arange(n).astype(str).astype(object)
    else:
        run_ids = np.array(given, dtype=object)[group]
        unnamed = np.array([g is None for g in given], dtype=bool)[group]
        run_ids[unnamed] = np.flatnonzero(unnamed).astype(str).astype(object)
        first: dict = {}
        for i, run_id in enumerate(run_ids.tolist()):
            j = first.setdefault(run_id, i)
            if j != i:
                how = "" if not (unnamed[i] or unnamed[j]) else " (a run without run_id is labelled by its index)"
                name = row_name(j) if row_name is not None else field_of(j, "")
                _error(field_of(i, "run_id"), f'"{run_id}" is already the run_id of {name}; a run_id labels one '
                                              f"result row{how}")
    return parsed, group, run_ids


def normalise_runs(runs: Any, *, base_dir: str | None = None, field_of=None, row_name=None) -> list[_Spec]:
    """The runs as specs (see _normalise). `field_of(i, key)` names a field in errors (default
    `runs[i].key`); relative paths resolve against `base_dir` when given. The specs of one row
    object share its parsed values."""
    parsed, group, run_ids = _normalise(runs, base_dir, field_of, row_name)
    specs = []
    for i, (g, run_id) in enumerate(zip(group.tolist(), run_ids.tolist())):
        row = parsed[g]
        vehicle, cycle, pf, pax, model, overrides, _, template = row
        given = template.copy()
        given["run_id"] = run_id
        spec = _Spec(i, run_id, vehicle, cycle, pf, pax, model, overrides, given)
        spec.parsed = row
        specs.append(spec)
    return specs


# ----------------------------------------------------------------------------------------------
# Inputs, read once per batch. A "variant" is a vehicle's text with its overrides applied; a
# "cycle input" is what a worker needs to build the cycle.

class _Inputs:
    """Reads each distinct vehicle and cycle once; hands out content keys and failures."""

    def __init__(self):
        self._vehicle_text: dict = {}   # source key -> (text, source, sha) or InputError
        self._axles: dict = {}          # vehicle sha -> whether it has vehicle.axles
        self._cycles: dict = {}         # source key -> (payload, record) or error message

    def vehicle(self, vehicle):
        key = ("default",) if vehicle is None else (
            ("dict", id(vehicle)) if isinstance(vehicle, Mapping) else ("text", os.fspath(vehicle)))
        if key not in self._vehicle_text:
            try:
                if vehicle is not None and not isinstance(vehicle, Mapping) and os.fspath(vehicle).lstrip().startswith("{"):
                    vehicle = os.fspath(vehicle)  # JSON text given as a path-like
                text, source = vehicle_input(vehicle)
                self._vehicle_text[key] = (text, source, _core.sha256_hex(text))
            except _core.InputError as e:
                self._vehicle_text[key] = e
        return self._vehicle_text[key]

    def has_axles(self, vehicle) -> bool:
        """Whether the vehicle file gives per-axle tyre data (vehicle.axles)."""
        base = self.vehicle(vehicle)
        if isinstance(base, Exception):
            raise base
        if base[2] not in self._axles:
            try:
                document = json.loads(base[0])
                self._axles[base[2]] = isinstance(document.get("vehicle"), dict) and "axles" in document["vehicle"]
            except (ValueError, AttributeError):
                self._axles[base[2]] = False  # not a vehicle document: the core's loader says why
        return self._axles[base[2]]

    def cycle(self, cycle):
        """(payload, record): payload is ("csv", text) or ("columns", dict of arrays) or ("default",)."""
        key = ("default",) if cycle is None else (
            ("text", os.fspath(cycle)) if isinstance(cycle, (str, os.PathLike)) else ("object", id(cycle)))
        if key not in self._cycles:
            try:
                if cycle is None:
                    text = _core.default_cycle_csv()
                    found = (("csv", text.decode(), "cycle"),
                             ("cycle", "embedded:" + _core.default_cycle_name(), _core.sha256_hex(text)))
                elif isinstance(cycle, (str, os.PathLike)):
                    source = os.fspath(cycle)
                    # hes.simulate's reader (size limit, no wait on a FIFO) and its bytes as read: the
                    # core refuses text that is not UTF-8, as every other front end does.
                    text = _read(source, "cycle")
                    found = (("csv", text, "cycle"), ("cycle", source, _core.sha256_hex(text)))
                else:
                    _, record = load_cycle(cycle)  # checks the columns and gives the digest of what runs
                    columns = {k: cycle[k] for k in ("time_s", "speed_kmh", "grade_percent", "altitude_m", "phase", "gear")
                               if k in cycle}
                    columns = {k: (list(map(str, v)) if k == "phase" else [float(x) for x in v]) for k, v in columns.items()}
                    found = (("columns", columns), tuple(record))
                self._cycles[key] = found
            except _core.InputError as e:
                self._cycles[key] = e
        found = self._cycles[key]
        if isinstance(found, Exception):
            raise found
        return found


def _object_key(value):
    """A run's vehicle or cycle as a key: text by value, anything else by object."""
    return value if value is None or value.__class__ is str else id(value)


def _input_error(field, reason):
    try:
        _core.raise_input_error(field, reason)
    except _core.InputError as e:
        return e


def run_key(vehicle_sha: str, cycle_sha: str, spec: _Spec) -> str:
    """Stable identity of a run: the same inputs and settings give the same key in any session."""
    return _run_key(vehicle_sha, cycle_sha, spec.payload_fraction, spec.passengers, spec.model, spec.overrides)


def _run_key(vehicle_sha, cycle_sha, payload_fraction, passengers, model, overrides) -> str:
    """SHA-256 of the spec as json.dumps(spec, sort_keys=True, separators=(",", ":")) writes it
    (keys: cycle, hes, model, overrides, passengers, payload_fraction, vehicle), put together
    here without the encoder: a sweep hashes one spec per run. The digests are hex, so quoting
    them is all json.dumps would do."""
    text = "".join(('{"cycle":"', cycle_sha, '","hes":', _json_text(_core.version()), ',"model":', _json_text(model),
                    ',"overrides":[', ",".join(f'["{k}",{_json_number(v)}]' for k, v in overrides),
                    '],"passengers":', _json_number(passengers), ',"payload_fraction":', _json_number(payload_fraction),
                    ',"vehicle":"', vehicle_sha, '"}'))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@functools.lru_cache(maxsize=64)
def _json_text(text: str) -> str:
    return json.dumps(text)


def _json_number(x) -> str:
    """A number (or None) as json.dumps writes it."""
    if x is None:
        return "null"
    kind = x.__class__
    if kind is float and math.isfinite(x):
        return float.__repr__(x)
    if kind is int:
        return int.__repr__(x)
    return json.dumps(x)


# ----------------------------------------------------------------------------------------------
# Execution. A task is (run indices, vehicle key, model, cycle key, variant); a chunk is a list of
# tasks with the vehicle texts and cycle payloads it needs. Each (vehicle, model) is loaded and
# prepared once (hes.prepare: tables derived once) per batch on threads, per worker process on
# processes and Dask (cached by content key); the runs of a chunk are one call of the core's
# simulate_many per prepared vehicle, with the GIL released.

_PREPARED: dict = {}
_LOADED_CYCLES: dict = {}
_CACHE_LIMIT = 512  # prepared vehicles (and cycles) a worker process keeps
_WHTC_WITHOUT_PHASE = (1 / 3, 1 / 3, 1 / 3)


def _cached(cache, worker_cache, key, build):
    """cache[key], built once by build(); an InputError is cached as the value. The worker
    process's own cache is bounded (cleared at _CACHE_LIMIT entries)."""
    found = cache.get(key)
    if found is None:
        if cache is worker_cache and len(cache) >= _CACHE_LIMIT:
            cache.clear()
        try:
            found = build()
        except _core.InputError as e:
            found = e
        cache[key] = found
    return found


def _prepared_vehicle(key, texts, cache=None):
    cache = _PREPARED if cache is None else cache
    vkey, model = key
    text, source, sha = texts[vkey]

    def build():
        # The loaded vehicle, shared by its presets, sits in the same cache under its own key.
        vehicle = _cached(cache, None, vkey, lambda: _core.load_vehicle_json(text))  # bytes: the core checks UTF-8
        if isinstance(vehicle, Exception):
            raise vehicle
        return _core.prepare(vehicle, ("vehicle", source, sha), _WHTC_WITHOUT_PHASE, model, [])

    return _cached(cache, _PREPARED, key, build)


def _loaded_cycle(key, payloads, cache=None):
    cache = _LOADED_CYCLES if cache is None else cache
    payload, record = payloads[key]

    def build():
        if payload[0] == "csv":
            return (_core.parse_cycle_csv(payload[1], payload[2]), tuple(record))
        return (load_cycle(payload[1])[0], tuple(record))

    return _cached(cache, _LOADED_CYCLES, key, build)


_SHAPES: dict = {}  # document layout -> column names of its numbers in walk order


def _walk(mapping, values):
    for v in mapping.values():
        if v.__class__ is dict:
            _walk(v, values)
        else:
            values.append(v)


def _names(document) -> tuple:
    names = []

    def put(prefix, mapping, skip_phase):
        for k, v in mapping.items():
            if isinstance(v, dict):
                put(prefix + k + ".", v, False)
            elif not (skip_phase and k == "phase"):
                names.append(prefix + k)

    put("", document["summary"], False)
    for phase, values in document["phases"].items():
        put(phase + ".", values, True)
    return tuple(names) + _VEHICLE_NUMBERS


_VEHICLE_NUMBERS = ("mass_kg", "payload_kg")
_VEHICLE_TEXTS = ("vehicle_name", "fuel")


def flatten_document(document: dict) -> tuple:
    """The summary columns of one run as (names, numbers, texts): the whole cycle's fields by name
    (nested ones joined by dots, e.g. `energy_kwh.air_drag`), each phase's as
    `urban.co2_g_per_km`, the simulated mass and payload; texts are the vehicle's name and fuel.
    `names` is one shared tuple per document layout; numbers may hold None (no value). A fourth
    element is the document's warnings."""
    summary, phases = document["summary"], document["phases"]
    values: list = []
    _walk(summary, values)
    for phase in phases.values():
        for k, v in phase.items():
            if v.__class__ is dict:
                _walk(v, values)
            elif k != "phase":
                values.append(v)
    vehicle = document["vehicle"]
    values.append(vehicle.get("mass_kg"))
    values.append(vehicle.get("payload_kg"))
    # The names depend only on the layout, so they are worked out once per layout.
    shape = (len(values), tuple(summary), tuple(phases))
    names = _SHAPES.get(shape)
    if names is None:
        names = _names(document)
        if len(names) != len(values):
            raise RuntimeError("summary document: names and values disagree")
        _SHAPES[shape] = names
    return names, values, (vehicle.get("name"), vehicle.get("fuel")), list(document.get("warnings", ()))


# The table path: the core's summary_table gives the numbers of a call's runs as one float64
# array (columns generated from its summary field tables, no JSON text). A run's columns are those
# flatten_document gives its document: the whole cycle's, each of its cycle's phases in order,
# mass_kg and payload_kg.
_LAYOUTS: dict = {}  # (the call's columns, a cycle's phase names) -> (names, their columns' indices)
_NAMES: dict = {}  # names -> the one shared tuple of them (so _frame groups runs across calls)
_SUMMARY_PATH = "table"  # "json": the summary documents as text, parsed (kept to test one against the other)


def _layout(columns: tuple, phases: tuple):
    key = (columns, phases)
    found = _LAYOUTS.get(key)
    if found is None:
        where = {c: j for j, c in enumerate(columns)}
        names = _core.SUMMARY_COLUMNS + tuple(p + "." + c for p in phases for c in _core.PHASE_SUMMARY_COLUMNS) \
            + _VEHICLE_NUMBERS
        names = _NAMES.setdefault(names, names)
        found = _LAYOUTS[key] = (names, np.array([where[n] for n in names], dtype=np.intp))
    return found


def _blocks(vehicle, runnable: list) -> list:
    """The summaries of runs of one prepared vehicle, one call of the core: runnable is [(task,
    loaded cycle)], a task's runs sharing its cycle and variant. Per cycle a block (run indices,
    names, numbers: a float64 array runs x names with NaN where summary.json has null, (vehicle
    name, fuel), each run's warnings as summary.json's `warnings`)."""
    cycles = []
    for t, cycle in runnable:
        cycles += [cycle[0]] * len(t[0])
    if len(runnable) == 1:  # one variant for every run (simulate_many's pairing)
        variants = [runnable[0][0][4]] if runnable[0][0][4] else []
    elif any(t[4] for t, _ in runnable):
        variants = [t[4] for t, _ in runnable for _ in range(len(t[0]))]
    else:
        variants = []
    out = []
    if _SUMMARY_PATH == "table":
        columns, table, warnings = vehicle.summary_table(cycles, variants, 1, False, True)
        columns = tuple(columns)
        texts = (vehicle.vehicle_name, vehicle.fuel)
        start = 0
        for cycle, group in itertools.groupby(runnable, key=lambda r: r[1][0]):  # tasks of one cycle: one block
            where = [t[0] for t, _ in group]
            where = where[0] if len(where) == 1 else np.concatenate(where)
            m = len(where)
            names, index = _layout(columns, tuple(cycle.phase_names))
            out.append((where, names, table[start:start + m][:, index], texts, warnings[start:start + m]))
            start += m
        return out
    records = [cycle[1] for t, cycle in runnable for _ in range(len(t[0]))]
    if len(cycles) == 1:  # one run: its variant's fields named as run() names them
        documents = [vehicle.run(cycles[0], records[0], variants[0] if variants else {}, False).summary_json()]
    else:
        documents = vehicle.summaries_many(cycles, records, variants, 1, False)
    start = 0
    for t, _ in runnable:
        flat = [flatten_document(_loads(d)) for d in documents[start:start + len(t[0])]]
        start += len(t[0])
        begin = 0
        for j in range(1, len(flat) + 1):  # runs of one layout and vehicle texts as one block
            if j == len(flat) or flat[j][0] is not flat[begin][0] or flat[j][2] != flat[begin][2]:
                out.append((t[0][begin:j], flat[begin][0], np.array([f[1] for f in flat[begin:j]], dtype=np.float64),
                            flat[begin][2], [f[3] for f in flat[begin:j]]))
                begin = j
    return out


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    message = text[0] if text else ""
    return message if isinstance(e, _core.InputError) else f"{type(e).__name__}: {message}"


def run_chunk(tasks, texts, payloads, prepared=None, cycles=None):
    """Runs a chunk of tasks [(run indices, vehicle key, model, cycle key, variant)]; returns
    (blocks, failures): the blocks of _blocks, and [(run indices, one-line error)].
    prepared/cycles: loaded inputs by key (threads share the batch's); None: this process's cache."""
    blocks, failed = [], []
    for (vkey, model), group in itertools.groupby(tasks, key=lambda t: (t[1], t[2])):
        group = list(group)
        vehicle = _prepared_vehicle((vkey, model), texts, prepared)
        if isinstance(vehicle, Exception):
            failed += [(t[0], _one_line(vehicle)) for t in group]
            continue
        runnable = []
        for t in group:
            cycle = _loaded_cycle(t[3], payloads, cycles)
            if isinstance(cycle, Exception):
                failed.append((t[0], _one_line(cycle)))
            else:
                runnable.append((t, cycle))
        if not runnable:
            continue
        try:
            blocks += _blocks(vehicle, runnable)
            continue
        except Exception:  # noqa: BLE001 - one bad run fails the call: run each alone for its own row
            pass
        for t, cycle in runnable:
            for index in t[0]:
                one = np.array([index], dtype=np.intp)
                try:
                    blocks += _blocks(vehicle, [((one,) + tuple(t[1:]), cycle)])
                except Exception as e:  # noqa: BLE001 - a failed run is a row, never the end of the batch
                    failed.append((one, _one_line(e)))
    return blocks, failed


# ----------------------------------------------------------------------------------------------

def _chunks(items: Sequence, size: int):
    for start in range(0, len(items), size):
        yield items[start:start + size]


MAX_WORKERS_PER_CORE = 4  # local workers (threads, processes, LocalCluster workers) per usable core


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


class _Progress:
    def __init__(self, total: int, progress):
        self.bar = None
        show = progress if progress is not None else (total >= PROGRESS_MIN_RUNS and sys.stderr.isatty())
        if show and total:
            try:
                from tqdm.auto import tqdm
            except ImportError:
                if progress:
                    _error("progress", "needs tqdm (pip install tqdm)")
                return
            self.bar = tqdm(total=total, unit="run", desc="hes batch", file=sys.stderr)

    def update(self, n):
        if self.bar is not None:
            self.bar.update(n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _execute(jobs, backend: str, workers: int, scheduler, on_done):
    """Runs the jobs [(tasks, texts, payloads)], calling on_done(run_chunk's result) per finished job."""
    if backend == "threads":
        vehicles, cycles = {}, {}  # this batch's prepared vehicles and cycles, each made once before the threads start
        for tasks, texts, payloads in jobs:
            for key in {(t[1], t[2]) for t in tasks}:
                if key not in vehicles:
                    _prepared_vehicle(key, texts, vehicles)
            for key in payloads:
                if key not in cycles:
                    _loaded_cycle(key, payloads, cycles)
        if workers == 1:
            for job in jobs:
                on_done(run_chunk(*job, vehicles, cycles))
            return
        from concurrent.futures import ThreadPoolExecutor

        pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="hes-batch")
        _drain(pool, {pool.submit(run_chunk, *job, vehicles, cycles): job for job in jobs}, on_done)
        return
    if backend == "processes":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # forkserver: no fork of a process that may hold threads (the caller's, tqdm's).
        context = multiprocessing.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
        _drain(pool, {pool.submit(run_chunk, *job): job for job in jobs}, on_done)
        return
    if backend == "dask":
        try:
            from distributed import Client, LocalCluster, as_completed
        except ImportError:
            _error("backend", 'dask needs the distributed package (pip install "dask[distributed]")')
        cluster = None
        if scheduler is None:
            try:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
            except Exception as e:  # noqa: BLE001 - one line, not the cluster's traceback
                _error("backend", f"dask could not start a LocalCluster ({_one_line(e)})")
            client = Client(cluster)
        elif isinstance(scheduler, Client):
            client = scheduler
        else:
            try:
                client = Client(scheduler)  # waits distributed.comm.timeouts.connect (dask config)
            except (OSError, TimeoutError) as e:
                _error("scheduler", f'cannot reach the Dask scheduler "{scheduler}" ({_one_line(e)})')
        try:
            futures = [client.submit(run_chunk, *job, pure=False) for job in jobs]
            owner = {f.key: job for f, job in zip(futures, jobs)}
            for future in as_completed(futures):
                on_done(_job_result(future, owner[future.key]))
        finally:
            if client is not scheduler:
                client.close()
            if cluster is not None:
                cluster.close()
        return
    _error("backend", f'must be one of {", ".join(BACKENDS)}, got "{backend}"')


def _drain(pool, futures: dict, on_done) -> None:
    """Hands each finished job to on_done; on an interrupt, drops the jobs not started and returns
    at once (the caller saves what finished)."""
    from concurrent.futures import as_completed

    try:
        for future in as_completed(futures):
            on_done(_job_result(future, futures[future]))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _job_result(future, job):
    try:
        return future.result()
    except Exception as e:  # noqa: BLE001 - a worker that died fails its runs, not the batch
        return [], [(task[0], "worker failed: " + _one_line(e)) for task in job[0]]


def batch(runs: Any, *, workers: int | None = None, backend: str = "threads", scheduler: Any = None,
          out: os.PathLike | str | None = None, progress: bool | None = None, base_dir: str | None = None,
          chunk_size: int | None = None, strict: bool = False) -> pd.DataFrame:
    """Simulates many runs; returns one row per run in input order.

    runs: a list of dicts or a DataFrame with the keys `vehicle` (path, JSON text or dict;
    default the embedded truck), `cycle` (path, DataFrame or dict of columns; default the embedded
    demonstration cycle), and optionally `run_id`, `payload_fraction`, `passengers`, `model`
    ("paper" or "vecto") and the overrides `cda_m2`, `rolling_resistance_coefficient`,
    `final_drive_ratio`. Empty cells (None, NaN, "") mean "as in the vehicle file".
    workers: parallel runs (default: the usable cores). backend: "threads" (default; the fastest
    measured, docs/batch.md), "processes" or "dask" (a LocalCluster of `workers` processes, or
    the scheduler at `scheduler`, an address or a distributed.Client). out: Parquet file to
    stream results into and to resume from. progress: tqdm bar (None: on a terminal for batches
    of PROGRESS_MIN_RUNS runs or more). base_dir: where relative paths in runs resolve.
    strict: a run with warnings fails (status "error", the one-line message of
    `hes.simulate(..., strict=True)`, no numbers), as `--strict` does for `hes run`.

    Columns: the run keys, `status` ("ok"/"error"), `error`, `warnings` (the run's list of
    warnings, as `Result.warnings`; None for a failed run), `run_key`, the vehicle and cycle
    SHA-256, then the flattened summary (`co2_g_per_km`, `energy_kwh.air_drag`, ...,
    `urban.co2_g_per_km`, ...) and `vehicle_name`, `fuel`, `mass_kg`, `payload_kg`.
    `df.attrs` holds `runs_simulated`, `runs_reused` (taken from `out`) and
    `runs_refused_strict` (runs failed by strict=True for their warnings).
    """
    if backend not in BACKENDS:
        _error("backend", f'must be one of {", ".join(BACKENDS)}, got "{backend}"')
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        _error("workers", f"must be a whole number >= 1, got {workers!r}")
    if not isinstance(strict, bool):
        _error("strict", f"must be True or False, got {strict!r}")
    cores = _default_workers()
    if workers is not None and workers > MAX_WORKERS_PER_CORE * cores and not (backend == "dask" and scheduler is not None):
        # Each local worker is a thread, a process or a Dask worker process of this machine:
        # 100000 of them exhausted it before one run began. The runs are CPU-bound, so workers
        # beyond the cores add only overhead; a remote scheduler's cluster is not limited here.
        _error("workers", f"{workers} local workers on {cores} usable core{'s' if cores > 1 else ''}: at most "
                          f"{MAX_WORKERS_PER_CORE * cores} ({MAX_WORKERS_PER_CORE} per core)")
    workers = cores if workers is None else workers
    parsed, group, run_ids = _normalise(runs, base_dir)
    store = None
    if out is not None:
        from .batch_store import Store
        store = Store(out)
    n = len(group)

    # Each distinct row resolved once (its inputs read, its loading checked, its key hashed); the
    # runs' columns are then its values taken by `group`, with no Python object per run.
    inputs = _Inputs()
    texts: dict = {}
    payloads: dict = {}
    run_keys: dict = {}  # the same spec, the same key: hashed once
    errors, vshas, cshas, keys, tasks = [], [], [], [], []
    found_inputs: dict = {}  # (vehicle, cycle, model, a rolling resistance override?) -> what they resolved to
    loading_errors: dict = {}  # (payload_fraction, passengers) -> the loading rule's message, or None
    for g, (vehicle, cycle, pf, pax, model, overrides, _, _) in enumerate(parsed):
        rrc = any(k == "rolling_resistance_coefficient" for k, _ in overrides)
        ikey = (_object_key(vehicle), _object_key(cycle), model, rrc)  # parsed keeps the objects alive
        found = found_inputs.get(ikey)
        if found is None:
            error = vsha = csha = base = payload = record = None
            try:
                base = inputs.vehicle(vehicle)
                if isinstance(base, Exception):
                    raise base
                vsha = base[2]
                if rrc and model == "vecto" and inputs.has_axles(vehicle):
                    raise _input_error("rolling_resistance_coefficient", "model vecto uses the vehicle's per-axle rolling "
                                       "resistance (vehicle.axles); this override would have no effect")
                payload, record = inputs.cycle(cycle)
                csha = record[2]
            except _core.InputError as e:
                error = _one_line(e)
            found = found_inputs[ikey] = (error, vsha, csha, base, payload, record)
        error, vsha, csha, base, payload, record = found
        if error is None:  # the rule and message of every front end (hes::check_loading)
            error = loading_errors.get((pf, pax), False)
            if error is False:
                try:
                    _core.check_loading(pf, pax)
                    error = None
                except _core.InputError as e:
                    error = _one_line(e)
                loading_errors[(pf, pax)] = error
        if error is not None:
            errors.append(error)
            vshas.append(vsha)
            cshas.append(csha)
            keys.append(None)
            continue
        variant = dict(overrides)
        texts[vsha] = base
        payloads[csha] = (payload, record)
        identity = (vsha, csha, pf, pax, model, overrides)
        key = run_keys.get(identity)
        if key is None:
            key = run_keys[identity] = _run_key(vsha, csha, pf, pax, model, overrides)
        if pf is not None:
            variant["payload_fraction"] = pf
        if pax is not None:
            variant["passengers"] = pax
        errors.append(None)
        vshas.append(vsha)
        cshas.append(csha)
        keys.append(key)
        tasks.append((g, vsha, model, csha, variant))  # the variant dict is shared by the row's runs; nothing writes to it

    def per_run(values, dtype=object):
        return np.array(values, dtype=dtype)[group]

    templates = [p[7] for p in parsed]
    columns = {"run_id": run_ids}
    for name in RUN_KEYS[1:]:
        values = [t[name] for t in templates]
        if name in ("vehicle", "cycle", "model"):
            columns[name] = per_run(values)
        elif name == "passengers":
            mask = per_run([v is None for v in values], bool)
            columns[name] = pd.arrays.IntegerArray(per_run([0 if v is None else v for v in values], np.int64), mask)
        else:
            columns[name] = per_run(values, np.float64)  # None -> NaN
    status = columns["status"] = per_run(["error" if e is not None else None for e in errors])
    error = columns["error"] = per_run(errors)
    columns["run_key"] = per_run(keys)
    columns["vehicle_sha256"] = per_run(vshas)
    columns["cycle_sha256"] = per_run(cshas)

    # The runs of each distinct row, in input order.
    order = np.argsort(group, kind="stable")
    ends = np.cumsum(np.bincount(group, minlength=len(parsed)))

    def members(g):
        return order[(ends[g - 1] if g else 0):ends[g]]

    blocks: list = []  # (run indices, names, numbers, vehicle texts, warnings) of the runs with a summary
    reused = 0
    if store is not None:
        done = store.done()
        pending = []
        for task in tasks:
            found = done.get(keys[task[0]])
            if found is None:
                pending.append(task)
                continue
            names, values, pair, warned = found
            where = members(task[0])
            blocks.append((where, names, np.tile(np.asarray(values, dtype=np.float64), (len(where), 1)), pair,
                           [list(warned) for _ in range(len(where))]))
            status[where] = "ok"
            reused += len(where)
        tasks = pending

    todo = sum(len(members(t[0])) for t in tasks)
    if chunk_size is None:
        per_worker = 4 if backend == "threads" else 2
        chunk_size = max(1, min(256 if backend == "threads" else 1000, math.ceil(todo / (workers * per_worker))))
    chunk_size = int(chunk_size)
    # Grouped by vehicle, model and cycle so that a chunk is few calls of simulate_many and a
    # worker meets few distinct inputs; a task here is a slice of one row's runs.
    tasks.sort(key=lambda t: (t[1], t[2], t[3], t[0]))
    jobs, part, room = [], [], chunk_size
    for g, vsha, model, csha, variant in tasks:
        where = members(g)
        start = 0
        while start < len(where):
            take = min(room, len(where) - start)
            part.append((where[start:start + take], vsha, model, csha, variant))
            start += take
            room -= take
            if room == 0:
                jobs.append(part)
                part, room = [], chunk_size
    if part:
        jobs.append(part)
    jobs = [(p, {t[1]: texts[t[1]] for t in p}, {t[3]: payloads[t[3]] for t in p}) for p in jobs]

    bar = _Progress(todo, progress)
    unsaved: list = []
    last_save = time.monotonic()

    def save():
        nonlocal last_save
        where = np.concatenate([b[0] for b in unsaved])
        local, start = [], 0
        for b in unsaved:
            local.append((np.arange(start, start + len(b[0])),) + tuple(b[1:]))
            start += len(b[0])
        store.write_part(_frame({k: v[where] for k, v in columns.items()}, local, len(where)))
        unsaved.clear()
        last_save = time.monotonic()

    def on_done(result):
        finished, failed = result
        count = 0
        for block in finished:
            status[block[0]] = "ok"
            blocks.append(block)
            count += len(block[0])
            if store is not None:  # only finished runs count as done
                unsaved.append(block)
        for where, message in failed:
            status[where] = "error"
            error[where] = message
            count += len(where)
        bar.update(count)
        if store is not None and unsaved and (sum(len(b[0]) for b in unsaved) >= 5000 or time.monotonic() - last_save > 10):
            save()

    try:
        _execute(jobs, backend, workers, scheduler, on_done)
    finally:
        bar.close()
        if store is not None and unsaved:
            save()
    refused = 0
    if strict:  # fresh and stored runs alike: a warning fails the run (hes::check_strict's message)
        for b, (where, names, numbers, pair, warned) in enumerate(blocks):
            keep = None
            for j, w in enumerate(warned):
                if not w:
                    continue
                try:
                    _core.check_strict_warnings(w)
                except _core.InputError as e:
                    status[where[j]] = "error"
                    error[where[j]] = _one_line(e)
                    keep = np.ones(len(where), dtype=bool) if keep is None else keep
                    keep[j] = False
                    refused += 1
            if keep is not None:
                blocks[b] = (where[keep], names, numbers[keep], pair, [w for w, k in zip(warned, keep) if k])
    frame = _frame(columns, blocks, n)
    if store is not None:
        store.finish(frame)
    frame.attrs["runs_simulated"] = todo
    frame.attrs["runs_reused"] = reused
    frame.attrs["runs_refused_strict"] = refused
    return frame


def _is_count(column: str) -> bool:
    name = column.rsplit(".", 1)[-1]
    return name == "steps" or name.endswith("_steps") or name == "gear_shifts"


def _frame(columns: dict, blocks: list, n: int) -> pd.DataFrame:
    """The result table of n runs from their key and status columns (arrays, one value per run)
    and the blocks of their summaries. One dtype per column whatever mix of fresh, failed and
    stored rows made it: counts are nullable integers, other numbers float64 (NaN where absent),
    text objects. The summary columns follow in the order of the runs: a layout's new names
    where its first run is."""
    by_layout: dict = {}  # names -> [first run, blocks]
    for block in blocks:
        if len(block[0]):
            found = by_layout.setdefault(block[1], [n, []])
            found[0] = min(found[0], int(block[0].min()))
            found[1].append(block)
    names_in_order = list(RUN_KEYS) + list(STATUS_COLUMNS)
    seen = set(names_in_order)
    for names in sorted(by_layout, key=lambda k: by_layout[k][0]):
        for name in names:
            if name not in seen and name not in VEHICLE_COLUMNS:
                seen.add(name)
                names_in_order.append(name)
    if by_layout:
        names_in_order += list(VEHICLE_COLUMNS)

    data = {name: columns[name] for name in names_in_order[:len(RUN_KEYS) + len(STATUS_COLUMNS)] if name != "warnings"}
    warnings = np.full(n, None, dtype=object)
    texts = {c: np.full(n, None, dtype=object) for c in _VEHICLE_TEXTS} if by_layout else {}
    numbers = {}
    for names, (_, group) in by_layout.items():
        where = np.concatenate([b[0] for b in group])
        block = group[0][2] if len(group) == 1 else np.concatenate([b[2] for b in group])
        for j, name in enumerate(names):
            column = numbers.get(name)
            if column is None:
                column = numbers[name] = np.full(n, np.nan)
            column[where] = block[:, j]
        for b in group:
            for c, text in zip(_VEHICLE_TEXTS, b[3]):
                texts[c][b[0]] = text
            for i, w in zip(b[0].tolist(), b[4]):  # one by one: numpy would stack equal-length lists
                warnings[i] = list(w)
    data["warnings"] = warnings
    for name in names_in_order[len(RUN_KEYS) + len(STATUS_COLUMNS):]:
        if name in texts:
            data[name] = texts[name]
            continue
        values = numbers.get(name)
        if values is None:
            values = np.full(n, np.nan)
        if _is_count(name):
            mask = np.isnan(values)
            data[name] = pd.arrays.IntegerArray(np.where(mask, 0, values).astype(np.int64), mask)
        else:
            data[name] = values
    return pd.DataFrame(data, columns=names_in_order)


def sweep(vehicle: Any = None, cycle: Any = None, table: Any = None, *, product: bool = False,
          **batch_options) -> pd.DataFrame:
    """A parameter sweep of one vehicle over one cycle: one run per row of `table`.

    table: a DataFrame, a list of dicts, or a dict of equal-length lists, with any of the run
    keys except vehicle and cycle (payload_fraction, passengers, model, cda_m2,
    rolling_resistance_coefficient, final_drive_ratio, run_id). product=True takes a dict of
    value lists and runs every combination (the first key varies slowest). Other keyword
    arguments go to hes.batch.
    """
    if table is None:
        _error("table", "a sweep needs a table of values")
    if isinstance(table, pd.DataFrame):
        rows = table.to_dict("records")
    elif isinstance(table, Mapping):
        names = list(table)
        values = []
        for name in names:
            column = table[name]
            if isinstance(column, (str, bytes)) or not isinstance(column, Iterable):
                _error(f"table.{name}", "must be a list of values")
            values.append(list(column))
        if product:
            rows = [dict(zip(names, combo)) for combo in itertools.product(*values)]
        else:
            lengths = {len(v) for v in values}
            if len(lengths) > 1:
                _error("table", "columns have different lengths " + ", ".join(f"{n}={len(v)}" for n, v in zip(names, values))
                       + "; pass product=True for every combination")
            rows = [dict(zip(names, combo)) for combo in zip(*values)]
    elif isinstance(table, Iterable) and not isinstance(table, (str, bytes)):
        if product:
            _error("table", "product=True needs a dict of value lists")
        rows = [dict(r) if isinstance(r, Mapping) else r for r in table]
    else:
        _error("table", f"must be a DataFrame, a list of dicts or a dict of lists, got {type(table).__name__}")
    runs = []
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping):
            _error(f"table[{i}]", f"must be a mapping, got {type(row).__name__}")
        for key in ("vehicle", "cycle"):
            if key in row:
                _error(f"table[{i}].{key}", "a sweep has one vehicle and one cycle; use hes.batch for several")
        runs.append({"vehicle": vehicle, "cycle": cycle, **row})
    return batch(runs, **batch_options)
