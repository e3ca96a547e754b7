"""The Python API: hand inputs to the C++ core, wrap its results. No model code lives here."""
from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd

from . import _core

_INT_COLUMNS = ("gear", "clutch_state", "speed_reduced")


def default_vehicle_text() -> str:
    """The embedded default vehicle (JSON text)."""
    return _core.default_vehicle_json().decode()


def default_cycle_text() -> str:
    """The embedded demonstration cycle (CSV text); not the regulatory K-WHVC trace."""
    return _core.default_cycle_csv().decode()


def _read(path: os.PathLike | str, role: str) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read()
    except OSError as e:
        _core.raise_input_error(f"{role} file", f'cannot open "{os.fspath(path)}" ({e.strerror})')


def load_vehicle(vehicle: Any = None) -> tuple[_core.Vehicle, tuple[str, str, str]]:
    """Vehicle from None (embedded default), a path, a JSON string or a dict; validated in C++.

    Returns the vehicle and its input record (role, source, sha256).
    """
    if vehicle is None:
        text = _core.default_vehicle_json()
        source = "embedded:" + _core.default_vehicle_name()
    elif isinstance(vehicle, Mapping):
        text = json.dumps(vehicle).encode()
        source = "python:dict"
    elif isinstance(vehicle, str) and vehicle.lstrip().startswith("{"):
        text = vehicle.encode()
        source = "python:json"
    elif isinstance(vehicle, (str, os.PathLike)):
        text = _read(vehicle, "vehicle")
        source = os.fspath(vehicle)
    else:
        _core.raise_input_error("vehicle", f"must be a path, a JSON string or a dict, got {type(vehicle).__name__}")
    return _core.load_vehicle_json(text.decode("utf-8", errors="replace")), ("vehicle", source, _core.sha256_hex(text))


def load_cycle(cycle: Any = None) -> tuple[_core.Cycle, tuple[str, str, str]]:
    """Cycle from None (embedded demonstration cycle), a CSV path, a DataFrame or a dict of columns
    (time_s, speed_kmh, optional grade_percent or altitude_m, optional phase)."""
    if cycle is None:
        text = _core.default_cycle_csv()
        return _core.parse_cycle_csv(text.decode(), "cycle"), ("cycle", "embedded:" + _core.default_cycle_name(),
                                                               _core.sha256_hex(text))
    if isinstance(cycle, (str, os.PathLike)):
        text = _read(cycle, "cycle")
        return _core.parse_cycle_csv(text.decode("utf-8", errors="replace"), "cycle"), (
            "cycle", os.fspath(cycle), _core.sha256_hex(text))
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
    """One simulation: the summary of the whole cycle, one per phase, and the per-step table."""

    summary: dict
    phases: dict
    steps: pd.DataFrame | None
    document: dict = field(repr=False)  # everything summary.json holds (tool, inputs, options, vehicle)
    _output: Any = field(repr=False, default=None)

    def write(self, out_dir: os.PathLike | str) -> None:
        """Writes summary.json and steps.csv exactly as `hes run` and `hes_cli` do."""
        self._output.write(os.fspath(out_dir))

    def summary_text(self) -> str:
        return self._output.summary_text()


def _result(output) -> Result:
    document = json.loads(output.summary_json())
    steps = None
    array = output.steps
    if array.size:
        names = list(output.phase_names)
        columns = {}
        for i, name in enumerate(output.step_columns):
            column = array[:, i]
            if name in _INT_COLUMNS:
                column = column.astype(np.int64)
            elif name == "phase":
                codes = column.astype(np.int64)
                column = pd.Categorical.from_codes(codes, categories=names) if names else pd.Categorical([None] * len(codes))
            columns[name] = column
        steps = pd.DataFrame(columns)
    return Result(summary=document["summary"], phases=document["phases"], steps=steps, document=document, _output=output)


def simulate(vehicle: Any = None, cycle: Any = None, *, payload_fraction: float | None = None,
             passengers: int | None = None, record_steps: bool = True,
             whtc_weights_outside_phases: tuple[float, float, float] | None = None, model: str = "paper",
             model_options: Mapping[str, Any] | None = None, whtc_weights: tuple | None = None) -> Result:
    """Simulates `vehicle` over `cycle` (defaults: the embedded truck and demonstration cycle).

    payload_fraction and passengers override the vehicle file's loading; whtc_weights_outside_phases
    (urban, rural, motorway) weight the engine's WHTC correction factors for steps outside
    urban/rural/motorway phases; it is not the Table 2 phase weighting (hes.certify). whtc_weights
    is its deprecated old name.
    model is "paper" (the HES paper, default) or "vecto" (VECTO 3.0.1 parity); model_options
    override single options, e.g. {"fuel_map": "bilinear"} (docs/model.md lists them).
    Bad input raises hes.InputError naming the field.
    """
    v, v_record = load_vehicle(vehicle)
    c, c_record = load_cycle(cycle)
    if payload_fraction is not None and not 0 <= payload_fraction <= 1:
        _core.raise_input_error("payload_fraction", f"must lie in [0, 1], got {payload_fraction}")
    if passengers is not None and (int(passengers) != passengers or passengers < 0):
        _core.raise_input_error("passengers", f"must be a whole number >= 0, got {passengers}")
    if whtc_weights is not None:
        warnings.warn("hes.simulate(whtc_weights=...) is deprecated: use whtc_weights_outside_phases", DeprecationWarning, 2)
        whtc_weights_outside_phases = whtc_weights if whtc_weights_outside_phases is None else whtc_weights_outside_phases
    weights = tuple(whtc_weights_outside_phases) if whtc_weights_outside_phases is not None else (1 / 3, 1 / 3, 1 / 3)
    if len(weights) != 3:
        _core.raise_input_error("whtc_weights_outside_phases", "needs three weights: urban, rural, motorway")
    overrides = [(str(k), str(v).lower() if isinstance(v, bool) else str(v)) for k, v in (model_options or {}).items()]
    output = _core.run_loaded(v, c, [v_record, c_record], -1.0 if payload_fraction is None else float(payload_fraction),
                              -1 if passengers is None else int(passengers), bool(record_steps),
                              tuple(float(w) for w in weights), str(model), overrides)
    return _result(output)
