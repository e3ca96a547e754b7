"""Cycles as tables: read a cycle CSV into a DataFrame, set phases from time boundaries, and turn
a measured real-road log (speed with a noisy GPS altitude, or a grade) into a cycle.

Real-road runs (paper section 2.3, cases 6-13) drive the measured speed and altitude. A GPS
altitude is noisy (metres, sample to sample); differenced over the few metres a vehicle moves in a
second it implies grades of tens of percent, which the core refuses above 40 %. `real_road_cycle`
therefore smooths the altitude over *distance* before taking the grade:

1. distance s_i from the speed trace (trapezoid, as the core does: ds = (v_i + v_i+1)/2 dt);
   samples at the same distance (standing still) are averaged into one;
2. the altitude is interpolated linearly onto a uniform distance grid (step min(1 m, L/50), but
   coarser where the log is so long that the grid would pass 2,000,000 points; a window under two
   grid steps leaves the altitude as measured);
3. a centred moving average of width L = altitude_smoothing_m is applied twice (a triangular
   kernel reaching L either side); at the ends the profile is extended by point reflection
   about the end of a straight line fitted over the last L (2 a_end - h(mirror)), which keeps a
   constant slope at the ends and does not double the end sample's noise;
4. the smoothed altitude is read back at s_i and the grade of step i is
   (h(s_i+1) - h(s_i)) / ds_i (0 where the vehicle does not move).

A symmetric kernel leaves a straight profile unchanged, so a constant grade is recovered exactly
away from grade changes, and a change of grade is spread over +-L. White altitude noise of
sigma is reduced to about sigma / sqrt(0.67 L / ds) in altitude. The default L = 300 m (tests:
tests/python/test_cycles.py pin the recovery of a known hill under 3 m noise). A log with a
grade column instead is integrated to an altitude and smoothed the same way; L = 0 turns
smoothing off.
"""
from __future__ import annotations

import io
import os
from typing import Any, Sequence

import numpy as np
import pandas as pd

from . import _core
from .api import _read  # the one reader of input files: size-limited, FIFO-safe, the C++ wording

DEFAULT_ALTITUDE_SMOOTHING_M = 300.0
PHASES = ("urban", "rural", "motorway")

# "name [unit]" headers of measured logs, as the core's CSV reader accepts them (cycle.cpp).
_ALIASES = {
    "time_s": (("time", "t"), "s"),
    "speed_kmh": (("speed", "v", "velocity", "vehicle speed"), "km/h"),
    "grade_percent": (("grade", "grad", "slope", "gradient"), "%"),
    "altitude_m": (("altitude", "alt", "elevation", "height"), "m"),
    "gear": (("gear",), "-"),
}
_KNOWN = ("time_s", "speed_kmh", "grade_percent", "altitude_m", "phase", "gear")


def _column(cell: str, source: str) -> str:
    cell = cell.strip()
    if "[" not in cell:
        return cell
    name, _, rest = cell.partition("[")
    name, unit = name.strip().lower(), rest.partition("]")[0].strip()
    for column, (names, expected) in _ALIASES.items():
        if name in names:
            if unit != expected:
                _core.raise_input_error(f"{source}.{column}", f"column \"{cell}\" has unit \"{unit}\", expected \"{expected}\"")
            return column
    return cell


def _read_table(path: os.PathLike | str, source: str) -> pd.DataFrame:
    return _table_of(_read(path, source), source)


def _table_of(raw: bytes, source: str) -> pd.DataFrame:
    text = raw.decode("utf-8", errors="replace").lstrip("\ufeff")
    try:
        frame = pd.read_csv(io.StringIO(text), comment="#", skipinitialspace=True, dtype=str, keep_default_na=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        _core.raise_input_error(source, f"not a readable CSV table ({str(e).splitlines()[0]})")
    frame.columns = [_column(str(c), source) for c in frame.columns]
    for c in frame.columns:
        if c not in _KNOWN:
            _core.raise_input_error(source, f"unknown column \"{c}\" (accepted: {', '.join(_KNOWN)})")
    out = {}
    for c in frame.columns:
        values = frame[c].str.strip()
        if c == "phase":
            out[c] = values.to_numpy(dtype=object)
            continue
        numbers = pd.to_numeric(values, errors="coerce")
        bad = np.flatnonzero(numbers.isna().to_numpy())
        if bad.size:
            _core.raise_input_error(f"{source}.{c}", f"not a number: \"{values.iloc[bad[0]]}\", data row {bad[0] + 1}")
        out[c] = numbers.to_numpy(dtype=np.float64)
    return pd.DataFrame(out)


def read_cycle(path: os.PathLike | str, source: str = "cycle") -> pd.DataFrame:
    """A cycle CSV as a DataFrame (columns time_s, speed_kmh, [grade_percent|altitude_m],
    [phase], [gear]), validated first by the core's own reader so errors are the same."""
    raw = _read(path, source)
    _core.parse_cycle_csv(raw.decode("utf-8", errors="replace"), source)
    return _table_of(raw, source)


def frame_of(cycle: Any, source: str = "cycle") -> pd.DataFrame:
    """A DataFrame of a cycle given as None (the embedded demonstration cycle), a path, a
    DataFrame or a dict of columns."""
    if cycle is None:
        text = _core.default_cycle_csv().decode()
        return _read_table_text(text, source)
    if isinstance(cycle, (str, os.PathLike)):
        return read_cycle(cycle, source)
    if isinstance(cycle, pd.DataFrame):
        return cycle.copy()
    if isinstance(cycle, dict):
        return pd.DataFrame(cycle)
    _core.raise_input_error(source, f"must be a path, a DataFrame or a dict, got {type(cycle).__name__}")


def _read_table_text(text: str, source: str) -> pd.DataFrame:
    return _table_of(text.encode(), source)


def with_phase_boundaries(frame: pd.DataFrame, boundaries_s: Sequence[float], source: str = "cycle") -> pd.DataFrame:
    """The cycle with its phase column set from two times t1 < t2: urban [t0, t1), rural
    [t1, t2), motorway [t2, end] (a step takes the phase of the sample it starts at)."""
    try:
        t1, t2 = (float(b) for b in boundaries_s)
    except (TypeError, ValueError):
        _core.raise_input_error("phase_boundaries_s", f"needs two times t1 t2 in s, got {boundaries_s!r}")
    t = np.asarray(frame["time_s"], dtype=np.float64)
    if not (np.isfinite(t1) and np.isfinite(t2) and t[0] < t1 < t2 < t[-1]):
        _core.raise_input_error("phase_boundaries_s", f"must satisfy t0 < t1 < t2 < t_end, i.e. {t[0]:g} < {t1:g} < "
                                                      f"{t2:g} < {t[-1]:g} s")
    out = frame.copy()
    out["phase"] = np.where(t < t1, "urban", np.where(t < t2, "rural", "motorway"))
    return out


def distance_m(time_s: np.ndarray, speed_kmh: np.ndarray) -> np.ndarray:
    """Distance at each sample from the speed trace (trapezoid), as the core integrates it."""
    v = np.asarray(speed_kmh, dtype=np.float64) / 3.6
    ds = 0.5 * (v[1:] + v[:-1]) * np.diff(np.asarray(time_s, dtype=np.float64))
    return np.concatenate([[0.0], np.cumsum(ds)])


MAX_GRID_POINTS = 2_000_000  # the distance grid of smooth_altitude: 16 MB a column at most


def _boxcar(z: np.ndarray, width: int) -> np.ndarray:
    c = np.concatenate([[0.0], np.cumsum(z)])
    return (c[width:] - c[:-width]) / width


def smooth_altitude(distance: np.ndarray, altitude: np.ndarray, window_m: float) -> np.ndarray:
    """Altitude smoothed over distance (module text, steps 1-3), at the given distances."""
    s = np.asarray(distance, dtype=np.float64)
    h = np.asarray(altitude, dtype=np.float64)
    if window_m <= 0 or s[-1] - s[0] <= 0:
        return h.copy()
    su, inverse = np.unique(s, return_inverse=True)
    hu = np.bincount(inverse, weights=h) / np.bincount(inverse)  # standing still: one mean altitude
    if su.size < 2:
        return np.full_like(h, hu[0])
    # The grid's step is min(1 m, L/50) but never so fine that the grid outgrows MAX_GRID_POINTS
    # (a window of 1e-9 m asked for 10^15 points); a window narrower than two grid steps then has
    # nothing to average and leaves the altitude as measured.
    step = max(min(1.0, window_m / 50.0), (su[-1] - su[0]) / MAX_GRID_POINTS)
    w = int(round(window_m / step))
    if w < 2:
        return h.copy()
    grid = np.arange(su[0], su[-1] + 0.5 * step, step)
    z = np.interp(grid, su, hu)
    if w % 2 == 0:
        w += 1
    pad = w  # two passes of a centred box of w points need w - 1 points either side
    # Point reflection about the end of a straight line fitted over the last window (not about
    # the end sample, whose noise the reflection would double); beyond the mirror image of the
    # whole log (a log shorter than the window) the fitted line continues.
    k = min(z.size, w)
    x = np.arange(k, dtype=np.float64)
    b_left, a_left = np.polyfit(x, z[:k], 1)
    b_right, c_right = np.polyfit(x, z[-k:], 1)
    a_right = c_right + b_right * (k - 1)
    j = np.arange(1, pad + 1)                                # distance from the end, in grid steps
    mirror = np.minimum(j, z.size - 1)
    left = np.where(j <= z.size - 1, 2 * a_left - z[mirror], a_left - b_left * j)[::-1]
    right = np.where(j <= z.size - 1, 2 * a_right - z[z.size - 1 - mirror], a_right + b_right * j)
    padded = np.concatenate([left, z, right])
    once = _boxcar(padded, w)                 # centred: index k of `once` is padded[k + (w-1)/2]
    twice = _boxcar(once, w)                  # now index k is padded[k + w - 1]
    smoothed = twice[pad - (w - 1):pad - (w - 1) + z.size]
    return np.interp(s, grid, smoothed)


def total_climb_m(altitude: np.ndarray) -> float:
    """Sum of the altitude's rises (m)."""
    d = np.diff(np.asarray(altitude, dtype=np.float64))
    return float(d[d > 0].sum())


def grade_percent(time_s: np.ndarray, speed_kmh: np.ndarray, altitude: np.ndarray) -> np.ndarray:
    """Grade of each step (percent) from an altitude at each sample (module text, step 4)."""
    s = distance_m(time_s, speed_kmh)
    ds = np.diff(s)
    dh = np.diff(np.asarray(altitude, dtype=np.float64))
    g = np.where(ds > 1e-9, dh / np.where(ds > 1e-9, ds, 1.0), 0.0)
    return 100.0 * np.concatenate([g, g[-1:]])


def real_road_cycle(log: Any, *, altitude_smoothing_m: float = DEFAULT_ALTITUDE_SMOOTHING_M,
                    source: str = "cycle") -> pd.DataFrame:
    """A measured log (CSV path or DataFrame: time_s, speed_kmh, altitude_m or grade_percent,
    optional phase) as a cycle for hes.simulate, with the altitude smoothed over distance.

    Returns a DataFrame with time_s, speed_kmh, grade_percent (derived), [phase], and for the
    record distance_m, altitude_measured_m, altitude_smoothed_m; `.attrs["real_road"]` holds the
    filter, the window and the total climb and steepest grade before and after smoothing.
    """
    if isinstance(log, (str, os.PathLike)):
        frame = _read_table(log, source)
    elif isinstance(log, (pd.DataFrame, dict)):
        frame = pd.DataFrame(log).copy()
    else:
        _core.raise_input_error(source, f"must be a path or a DataFrame, got {type(log).__name__}")
    for required in ("time_s", "speed_kmh"):
        if required not in frame:
            _core.raise_input_error(f"{source}.{required}", "column missing")
    try:
        altitude_smoothing_m = float(altitude_smoothing_m)
    except (TypeError, ValueError):
        _core.raise_input_error("altitude_smoothing_m", f"must be a number of metres, got {altitude_smoothing_m!r}")
    if not (np.isfinite(altitude_smoothing_m) and 0 <= altitude_smoothing_m <= 5000):
        _core.raise_input_error("altitude_smoothing_m", f"must lie in [0, 5000] m, got {altitude_smoothing_m:g}")
    t = np.asarray(frame["time_s"], dtype=np.float64)
    v = np.asarray(frame["speed_kmh"], dtype=np.float64)
    if t.size < 2:
        _core.raise_input_error(f"{source}.time_s", f"needs at least 2 samples, has {t.size}")
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        _core.raise_input_error(f"{source}.time_s", f"must increase strictly, data row {bad[0] + 2}")
    bad = np.flatnonzero(~(np.isfinite(v) & (v >= 0)))
    if bad.size:
        _core.raise_input_error(f"{source}.speed_kmh", f"must be finite and >= 0, data row {bad[0] + 1}")
    if "altitude_m" in frame and "grade_percent" in frame:
        _core.raise_input_error(f"{source}.altitude_m", "give grade_percent or altitude_m, not both")
    s = distance_m(t, v)
    out = pd.DataFrame({"time_s": t, "speed_kmh": v})
    if "altitude_m" in frame:
        measured = np.asarray(frame["altitude_m"], dtype=np.float64)
        origin = "altitude_m"
    elif "grade_percent" in frame:
        g = np.asarray(frame["grade_percent"], dtype=np.float64) / 100.0
        measured = np.concatenate([[0.0], np.cumsum(g[:-1] * np.diff(s))])
        origin = "grade_percent (integrated to an altitude)"
    else:
        measured, origin = np.zeros_like(t), "none (flat road)"
    bad = np.flatnonzero(~np.isfinite(measured))
    if bad.size:
        _core.raise_input_error(f"{source}.{'altitude_m' if 'altitude_m' in frame else 'grade_percent'}",
                                f"not finite, data row {bad[0] + 1}")
    smoothed = smooth_altitude(s, measured, altitude_smoothing_m)
    grade = grade_percent(t, v, smoothed)
    raw_grade = grade_percent(t, v, measured)
    worst = int(np.argmax(np.abs(grade)))
    if abs(grade[worst]) > 40:
        _core.raise_input_error("altitude_smoothing_m", f"the altitude smoothed over {altitude_smoothing_m:g} m still implies "
                                                        f"{grade[worst]:.1f} % at data row {worst + 1}; use a longer window")
    out["grade_percent"] = grade
    if "phase" in frame:
        out["phase"] = np.asarray(frame["phase"], dtype=object)
    out["distance_m"] = s
    out["altitude_measured_m"] = measured
    out["altitude_smoothed_m"] = smoothed
    out.attrs["real_road"] = {
        "altitude_from": origin,
        "filter": "moving average over distance applied twice (triangular kernel), ends point-reflected about a fitted line",
        "altitude_smoothing_m": altitude_smoothing_m,
        "distance_km": float(s[-1] / 1000.0),
        "total_climb_measured_m": total_climb_m(measured),
        "total_climb_smoothed_m": total_climb_m(smoothed),
        "max_abs_grade_measured_percent": float(np.max(np.abs(raw_grade))),
        "max_abs_grade_smoothed_percent": float(np.max(np.abs(grade))),
    }
    return out
