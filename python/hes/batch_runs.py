"""Many runs: `hes.batch` (a list or table of vehicle x cycle runs) and `hes.sweep` (one vehicle and
cycle, a table of parameter values), on local threads, local processes or Dask distributed.

Each distinct vehicle file is read once per batch and, per model preset, loaded, validated and
prepared by the core (`hes.prepare`: its tables derived once) once per batch on threads, once
per worker process on the process and Dask backends; each distinct cycle is parsed once. The
overrides `cda_m2`, `rolling_resistance_coefficient` and `final_drive_ratio`, and the loading,
are variants of the prepared vehicle (the core gives the numbers of the same change made in the
vehicle file), so a sweep never re-parses the vehicle. The runs of a chunk are one call of the
core's simulate_many, which releases the GIL, so threads run in parallel.

A run that fails (a missing file, a vehicle the core rejects, a payload fraction outside [0, 1])
gives a row with status "error" and the one-line message; the batch goes on. Runs given in a form
that cannot describe a run at all (an unknown key, text where a number belongs) raise
`hes.InputError` before anything runs.

With `out`, results are written to Parquet as they come, one complete part file per chunk in
`<out>.parts/`, then gathered into `out`; a later batch with the same `out` reads both and only
runs what is missing. A run is identified by `run_key`, a SHA-256 over the run's spec: the
content digests of its vehicle and cycle, its loading, model and overrides and the hes version
(not `run_id`, which is a label). Only runs with status "ok" count as done; failed runs are retried.
"""
from __future__ import annotations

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


def _parse_row(i, row, base_dir, field_of, nan_is_missing=True) -> tuple:
    """One run's row checked for shape: (vehicle, cycle, payload_fraction, passengers, model,
    overrides, run_id or None, the key columns of its result row with run_id None)."""
    if not isinstance(row, Mapping):
        _error(field_of(i, ""), f"must be a mapping of run keys, got {type(row).__name__}")
    if not _RUN_KEY_SET.issuperset(row):
        unknown = [k for k in row if k not in _RUN_KEY_SET]
        _error(field_of(i, str(unknown[0])), "unknown run key; known: " + ", ".join(RUN_KEYS))
    get = dict.fromkeys(RUN_KEYS)
    for k, v in row.items():
        if not _missing(v, nan_is_missing):
            get[k] = v
    vehicle = get["vehicle"]
    if vehicle is not None and not isinstance(vehicle, (str, os.PathLike, Mapping)):
        _error(field_of(i, "vehicle"), f"must be a path, a JSON string or a dict, got {type(vehicle).__name__}")
    if isinstance(vehicle, (str, os.PathLike)) and not is_json_text(vehicle):
        vehicle = _resolve(vehicle, base_dir)
    cycle = get["cycle"]
    if cycle is not None and not isinstance(cycle, (str, os.PathLike, Mapping, pd.DataFrame)):
        _error(field_of(i, "cycle"), f"must be a path, a DataFrame or a dict, got {type(cycle).__name__}")
    if isinstance(cycle, (str, os.PathLike)):
        cycle = _resolve(cycle, base_dir)
    pf = None if get["payload_fraction"] is None else _number(get["payload_fraction"], field_of(i, "payload_fraction"))
    pax = None if get["passengers"] is None else _number(get["passengers"], field_of(i, "passengers"))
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
    overrides = tuple((k, _number(get[k], field_of(i, k))) for k in OVERRIDE_KEYS if get[k] is not None)
    run_id = None if get["run_id"] is None else str(get["run_id"])
    given = {"run_id": None,
             "vehicle": _label(get["vehicle"], "embedded:" + _core.default_vehicle_name()),
             "cycle": _label(get["cycle"], "embedded:" + _core.default_cycle_name()),
             "payload_fraction": pf, "passengers": pax, "model": model}
    by_key = dict(overrides)
    for k in OVERRIDE_KEYS:
        given[k] = by_key.get(k)
    return vehicle, cycle, pf, pax, model, overrides, run_id, given


def normalise_runs(runs: Any, *, base_dir: str | None = None, field_of=None) -> list[_Spec]:
    """The runs as specs. `field_of(i, key)` names a field in errors (default `runs[i].key`);
    relative paths resolve against `base_dir` when given. A row object given several times (a
    list such as [run] * n) is checked once; its specs share the parsed values."""
    field_of = field_of or (lambda i, key: f"runs[{i}].{key}" if key else f"runs[{i}]")
    from_frame = isinstance(runs, pd.DataFrame)
    if from_frame:
        rows = runs.to_dict("records")
    elif isinstance(runs, Mapping):
        _error("runs", "must be a list of runs or a DataFrame, got a single mapping (use [run] or hes.sweep)")
    elif isinstance(runs, (str, bytes)) or not isinstance(runs, Iterable):
        _error("runs", f"must be a list of runs or a DataFrame, got {type(runs).__name__}")
    else:
        rows = list(runs)
    specs = []
    parsed_by_row: dict = {}  # id(row) -> parsed; `rows` keeps every row alive, so ids are not reused
    for i, row in enumerate(rows):
        parsed = parsed_by_row.get(id(row))
        if parsed is None:
            parsed = parsed_by_row[id(row)] = _parse_row(i, row, base_dir, field_of, from_frame)
        vehicle, cycle, pf, pax, model, overrides, run_id, template = parsed
        run_id = str(i) if run_id is None else run_id
        given = template.copy()
        given["run_id"] = run_id
        spec = _Spec(i, run_id, vehicle, cycle, pf, pax, model, overrides, given)
        spec.parsed = parsed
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


def _input_error(field, reason):
    try:
        _core.raise_input_error(field, reason)
    except _core.InputError as e:
        return e


def run_key(vehicle_sha: str, cycle_sha: str, spec: _Spec) -> str:
    """Stable identity of a run: the same inputs and settings give the same key in any session."""
    canonical = json.dumps({"hes": _core.version(), "vehicle": vehicle_sha, "cycle": cycle_sha,
                            "payload_fraction": spec.payload_fraction, "passengers": spec.passengers,
                            "model": spec.model, "overrides": [[k, v] for k, v in spec.overrides]},
                           sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:32]


# ----------------------------------------------------------------------------------------------
# Execution. A task is (index, vehicle key, model, cycle key, variant); a chunk is a list of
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


def _table_summaries(vehicle, cycles: list, variants: list) -> list:
    """The summaries of the runs (cycles paired with variants as simulate_many pairs them) as
    (names, numbers, texts, warnings), numbers a float64 row (NaN where the document has null),
    warnings the run's list (summary.json's `warnings`)."""
    columns, table, warnings = vehicle.summary_table(cycles, variants, 1, False, True)
    columns = tuple(columns)
    texts = (vehicle.vehicle_name, vehicle.fuel)
    first = cycles[0]
    if all(c is first for c in cycles):  # one cycle object (a batch's group): one layout, no per-run lookup
        names, index = _layout(columns, tuple(first.phase_names))
        return [(names, numbers, texts, w) for numbers, w in zip(table[:, index], warnings)]
    layouts = {}
    per_run = []
    for i in range(table.shape[0]):
        cycle = cycles[0] if len(cycles) == 1 else cycles[i]
        layout = layouts.get(id(cycle))
        if layout is None:
            layout = layouts[id(cycle)] = _layout(columns, tuple(cycle.phase_names))
        per_run.append(layout)
    out = [None] * len(per_run)
    by_layout: dict = {}
    for i, layout in enumerate(per_run):
        by_layout.setdefault(id(layout), (layout, []))[1].append(i)
    for (names, index), rows in by_layout.values():
        block = table[rows][:, index] if len(by_layout) > 1 else table[:, index]
        for i, numbers in zip(rows, block):
            out[i] = (names, numbers, texts, warnings[i])
    return out


def _one_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    message = text[0] if text else ""
    return message if isinstance(e, _core.InputError) else f"{type(e).__name__}: {message}"


def run_chunk(tasks, texts, payloads, prepared=None, cycles=None):
    """Runs a chunk of tasks; returns [(index, (names, values) of the summary or None, error or None)].
    prepared/cycles: loaded inputs by key (threads share the batch's); None: this process's cache."""
    out = []
    for (vkey, model), group in itertools.groupby(tasks, key=lambda t: (t[1], t[2])):
        group = list(group)
        vehicle = _prepared_vehicle((vkey, model), texts, prepared)
        if isinstance(vehicle, Exception):
            out += [(t[0], None, _one_line(vehicle)) for t in group]
            continue
        runnable, loaded, records = [], [], []
        for t in group:
            cycle = _loaded_cycle(t[3], payloads, cycles)
            if isinstance(cycle, Exception):
                out.append((t[0], None, _one_line(cycle)))
            else:
                runnable.append(t)
                loaded.append(cycle[0])
                records.append(cycle[1])
        if not runnable:
            continue
        variants = [t[4] for t in runnable]
        table = _SUMMARY_PATH == "table"
        try:
            # n cycles with n variants pair up; without any override, no variants at all.
            if table:
                summaries = _table_summaries(vehicle, loaded, variants if any(variants) else [])
            else:
                summaries = [flatten_document(_loads(d)) for d in
                             vehicle.summaries_many(loaded, records, variants if any(variants) else [], 1, False)]
        except Exception:  # noqa: BLE001 - one bad run fails the call: run each alone for its own row
            summaries = None
        if summaries is not None:
            out += [(t[0], summary, None) for t, summary in zip(runnable, summaries)]
            continue
        for t, cycle, record in zip(runnable, loaded, records):
            try:
                if table:
                    summary = _table_summaries(vehicle, [cycle], [t[4]] if t[4] else [])[0]
                else:
                    summary = flatten_document(_loads(vehicle.run(cycle, record, t[4], False).summary_json()))
                out.append((t[0], summary, None))
            except Exception as e:  # noqa: BLE001 - a failed run is a row, never the end of the batch
                out.append((t[0], None, _one_line(e)))
    return out


# ----------------------------------------------------------------------------------------------

def _chunks(items: Sequence, size: int):
    for start in range(0, len(items), size):
        yield items[start:start + size]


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
    """Runs the jobs [(tasks, texts, payloads)], calling on_done(results) per finished job."""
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
        return [(task[0], None, "worker failed: " + _one_line(e)) for task in job[0]]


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
    workers = _default_workers() if workers is None else workers
    specs = normalise_runs(runs, base_dir=base_dir)
    store = None
    if out is not None:
        from .batch_store import Store
        store = Store(out)

    inputs = _Inputs()
    rows: list = []       # per run: its key columns, status, error, run_key, digests
    summaries: list = [None] * len(specs)  # per run: (names, values) of its summary, once it ran
    texts: dict = {}
    payloads: dict = {}
    run_keys: dict = {}  # the same spec, the same key: hashed once
    tasks = []
    # Specs of one row object (normalise_runs) resolve alike: done once, by id of the parsed row.
    resolved: dict = {}  # id(spec.parsed) -> (error or None, vehicle sha, cycle sha, run_key, model, variant)
    for spec in specs:
        row = dict(spec.given)
        row.update(status=None, error=None, warnings=None, run_key=None, vehicle_sha256=None, cycle_sha256=None)
        rows.append(row)
        known = resolved.get(id(spec.parsed)) if spec.parsed is not None else None
        if known is not None:
            error, vsha, csha, key, model, variant = known
            row["vehicle_sha256"], row["cycle_sha256"] = vsha, csha
            if error is not None:
                row.update(status="error", error=error)
                continue
            row["run_key"] = key
            tasks.append((spec.index, vsha, model, csha, variant))
            continue
        try:
            base = inputs.vehicle(spec.vehicle)
            if isinstance(base, Exception):
                raise base
            row["vehicle_sha256"] = base[2]
            overrides = dict(spec.overrides)
            if ("rolling_resistance_coefficient" in overrides and spec.model == "vecto"
                    and inputs.has_axles(spec.vehicle)):
                raise _input_error("rolling_resistance_coefficient", "model vecto uses the vehicle's per-axle rolling "
                                   "resistance (vehicle.axles); this override would have no effect")
            payload, record = inputs.cycle(spec.cycle)
            row["cycle_sha256"] = record[2]
            # The rule and message of every front end (hes::check_loading).
            _core.check_loading(spec.payload_fraction, spec.passengers)
        except _core.InputError as e:
            row.update(status="error", error=_one_line(e))
            if spec.parsed is not None:
                resolved[id(spec.parsed)] = (row["error"], row["vehicle_sha256"], row["cycle_sha256"], None, None, None)
            continue
        texts[base[2]] = base
        payloads[record[2]] = (payload, record)
        identity = (base[2], record[2], spec.payload_fraction, spec.passengers, spec.model, spec.overrides)
        key = run_keys.get(identity)
        if key is None:
            key = run_keys[identity] = run_key(base[2], record[2], spec)
        row["run_key"] = key
        variant = overrides
        if spec.payload_fraction is not None:
            variant["payload_fraction"] = spec.payload_fraction
        if spec.passengers is not None:
            variant["passengers"] = spec.passengers
        tasks.append((spec.index, base[2], spec.model, record[2], variant))
        if spec.parsed is not None:  # the variant dict is shared by these runs' tasks; nothing writes to it
            resolved[id(spec.parsed)] = (None, base[2], record[2], key, spec.model, variant)

    reused = 0
    if store is not None:
        done = store.done()
        pending = []
        for task in tasks:
            found = done.get(rows[task[0]]["run_key"])
            if found is None:
                pending.append(task)
            else:
                summaries[task[0]] = found
                rows[task[0]]["status"] = "ok"
                reused += 1
        tasks = pending

    if chunk_size is None:
        per_worker = 4 if backend == "threads" else 2
        chunk_size = max(1, min(256 if backend == "threads" else 1000, math.ceil(len(tasks) / (workers * per_worker))))
    # Grouped by vehicle, model and cycle so that a chunk is few calls of simulate_many and a
    # worker meets few distinct inputs; rows go back to input order by index.
    tasks.sort(key=lambda t: (t[1], t[2], t[3], t[0]))
    jobs = []
    for part in _chunks(tasks, int(chunk_size)):
        jobs.append((part, {t[1]: texts[t[1]] for t in part}, {t[3]: payloads[t[3]] for t in part}))

    bar = _Progress(len(tasks), progress)
    unsaved: list = []
    last_save = time.monotonic()

    def save():
        nonlocal last_save
        store.write_part(_frame([rows[i] for i in unsaved], [summaries[i] for i in unsaved]))
        unsaved.clear()
        last_save = time.monotonic()

    def on_done(results):
        for index, summary, error in results:
            if error is None:
                summaries[index] = summary
                rows[index]["status"] = "ok"
                if store is not None:  # only finished runs count as done
                    unsaved.append(index)
            else:
                rows[index].update(status="error", error=error)
        bar.update(len(results))
        if store is not None and unsaved and (len(unsaved) >= 5000 or time.monotonic() - last_save > 10):
            save()

    try:
        _execute(jobs, backend, workers, scheduler, on_done)
    finally:
        bar.close()
        if store is not None and unsaved:
            save()
    refused = 0
    if strict:  # fresh and stored runs alike: a warning fails the run (hes::check_strict's message)
        for i, summary in enumerate(summaries):
            if summary is not None and summary[3]:
                try:
                    _core.check_strict_warnings(summary[3])
                except _core.InputError as e:
                    rows[i].update(status="error", error=_one_line(e))
                    summaries[i] = None
                    refused += 1
    frame = _frame(rows, summaries)
    if store is not None:
        store.finish(frame)
    frame.attrs["runs_simulated"] = len(tasks)
    frame.attrs["runs_reused"] = reused
    frame.attrs["runs_refused_strict"] = refused
    return frame


_TEXT_COLUMNS = frozenset(("run_id", "vehicle", "cycle", "model", "status", "error", "warnings", "run_key", "vehicle_sha256",
                           "cycle_sha256", "vehicle_name", "fuel"))


def _is_count(column: str) -> bool:
    name = column.rsplit(".", 1)[-1]
    return name == "steps" or name.endswith("_steps") or name == "gear_shifts"


def _frame(rows: list, summaries: list) -> pd.DataFrame:
    """The result table. One dtype per column whatever mix of fresh, failed and stored rows made
    it: counts are nullable integers, other numbers float64 (NaN where absent), text objects."""
    n = len(rows)
    groups: dict = {}  # id(names) -> (names, row indices, number lists, text pairs)
    for i, summary in enumerate(summaries):
        if summary is not None:
            group = groups.get(id(summary[0]))
            if group is None:
                group = groups[id(summary[0])] = (summary[0], [], [], [])
            group[1].append(i)
            group[2].append(summary[1])
            group[3].append(summary[2])
    columns = list(RUN_KEYS) + list(STATUS_COLUMNS)
    seen = set(columns)
    for names, _, _, _ in groups.values():
        for name in names:
            if name not in seen and name not in VEHICLE_COLUMNS:
                seen.add(name)
                columns.append(name)
    if groups:
        columns += list(VEHICLE_COLUMNS)
    head = len(RUN_KEYS) + len(STATUS_COLUMNS)

    data = {}
    for column in columns[:head]:
        values = [row[column] for row in rows]
        if column == "warnings":  # a list per run that has a summary (fresh or stored), None otherwise
            values = np.empty(n, dtype=object)
            for i, summary in enumerate(summaries):  # element by element: numpy would stack equal-length lists
                values[i] = None if summary is None else list(summary[3])
            data[column] = values
        elif column in _TEXT_COLUMNS:
            data[column] = np.array(values, dtype=object)
        elif column == "passengers":
            mask = np.array([v is None for v in values], dtype=bool)
            data[column] = pd.arrays.IntegerArray(np.array([0 if v is None else v for v in values], dtype=np.int64), mask)
        else:
            data[column] = np.array(values, dtype=np.float64)
    numbers = {c: np.full(n, np.nan) for c in columns[head:] if c not in _VEHICLE_TEXTS}
    texts = {c: np.full(n, None, dtype=object) for c in _VEHICLE_TEXTS} if groups else {}
    for names, indices, number_lists, text_pairs in groups.values():
        where = np.array(indices, dtype=np.intp)
        block = np.array(number_lists, dtype=np.float64)  # None -> NaN
        for j, name in enumerate(names):
            numbers[name][where] = block[:, j]
        for j, name in enumerate(_VEHICLE_TEXTS):
            texts[name][where] = [pair[j] for pair in text_pairs]
    for column in columns[head:]:
        if column in texts:
            data[column] = texts[column]
        elif _is_count(column):
            values = numbers[column]
            mask = np.isnan(values)
            data[column] = pd.arrays.IntegerArray(np.where(mask, 0, values).astype(np.int64), mask)
        else:
            data[column] = numbers[column]
    return pd.DataFrame(data, columns=columns)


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
