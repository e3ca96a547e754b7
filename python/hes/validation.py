"""Validation against measured tests (`hes validate`, `hes.validate`): the paper's section 3.1.

A cases file lists, per test, the vehicle, the cycle and the measured CO2 in g/km, optionally a
measured time series of engine speed and torque. Every case is simulated through hes.batch; the
result is a table like the paper's Table 5 (measured, simulated, relative error), the mean
absolute relative error, R^2, a correlation plot like Fig. 12 and, where series were measured,
overlays of engine speed and torque.

Definitions (written into every report):
- relative error of a case = (simulated - measured) / measured x 100 %, signed as in Table 5;
- MAE = the mean of |relative error| over the cases that ran (the paper's "mean absolute error");
- R^2 (`r2`) = the coefficient of determination of the least-squares straight line through
  (measured, simulated), i.e. the squared Pearson correlation: this is the paper's figure (its
  Table 5 numbers give 0.9796 this way, the paper prints 0.9797; MAE 4.57 %, printed 4.6 %);
- R^2 about the 1:1 line (`r2_identity`) = 1 - sum (sim - meas)^2 / sum (meas - mean meas)^2,
  which also penalises a common offset or slope (Table 5 gives 0.954). Both are reported.

Cases file, CSV (one case per row; lines starting with '#' are notes carried into the report)
or JSON ({"note": "...", "cases": [{...}, ...]} or a list of cases). Keys: `id`, `vehicle`,
`cycle`, `measured_co2_g_per_km`; optional `measured_series` (CSV with `time_s` and
`engine_speed_rpm` and/or `engine_torque_nm`), `group` (e.g. "chassis dynamometer"; MAE per
group), and the run keys of hes.batch: `payload_fraction`, `passengers`, `model`, `cda_m2`,
`rolling_resistance_coefficient`, `final_drive_ratio`. Relative paths are relative to the cases
file.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd

from . import _core, json_text
from .api import _read, prepare
from .batch_runs import OVERRIDE_KEYS, _missing, batch, normalise_runs

CASE_KEYS = ("id", "vehicle", "cycle", "measured_co2_g_per_km", "measured_series", "group", "payload_fraction",
             "passengers", "model") + OVERRIDE_KEYS
_RUN_KEYS = ("vehicle", "cycle", "payload_fraction", "passengers", "model") + OVERRIDE_KEYS
SERIES_COLUMNS = ("engine_speed_rpm", "engine_torque_nm")

DEFINITIONS = {
    "relative_error_percent": "(simulated - measured) / measured x 100, per case (sign as in the paper's Table 5)",
    "mae_percent": "mean of |relative_error_percent| over the cases that ran (the paper's mean absolute error)",
    "r2": "coefficient of determination of the least-squares line of simulated on measured CO2 = squared Pearson "
          "correlation (the paper's Fig. 12 figure: its Table 5 gives 0.9796 this way, printed 0.9797)",
    "r2_identity": "1 - sum((simulated - measured)^2) / sum((measured - mean measured)^2): R^2 about the 1:1 line",
    "series_rmse": "root mean square of simulated - measured, the simulation interpolated linearly at the measured times",
}


def _error(field: str, reason: str):
    _core.raise_input_error(field, reason)


# ----------------------------------------------------------------------------------------------
# Metrics

def relative_errors_percent(measured, simulated) -> np.ndarray:
    m = np.asarray(measured, dtype=float)
    s = np.asarray(simulated, dtype=float)
    return (s - m) / m * 100.0


def mean_absolute_error_percent(measured, simulated) -> float | None:
    e = relative_errors_percent(measured, simulated)
    return float(np.mean(np.abs(e))) if e.size else None


def r_squared(measured, simulated) -> float | None:
    """The paper's R^2: squared Pearson correlation of simulated and measured (the coefficient of
    determination of the least-squares line). None for fewer than 2 cases or no spread."""
    m = np.asarray(measured, dtype=float)
    s = np.asarray(simulated, dtype=float)
    if m.size < 2:
        return None
    dm, ds = m - m.mean(), s - s.mean()
    denominator = float(np.sum(dm * dm) * np.sum(ds * ds))
    if denominator == 0:
        return None
    return float(np.sum(dm * ds) ** 2 / denominator)


def r_squared_identity(measured, simulated) -> float | None:
    """R^2 about the 1:1 line: 1 - SS(sim - meas) / SS(meas - mean). None without spread."""
    m = np.asarray(measured, dtype=float)
    s = np.asarray(simulated, dtype=float)
    if m.size < 2:
        return None
    total = float(np.sum((m - m.mean()) ** 2))
    if total == 0:
        return None
    return 1.0 - float(np.sum((s - m) ** 2)) / total


# ----------------------------------------------------------------------------------------------
# Cases

def _read_cases_file(path: str) -> tuple[list[dict], list[str], list[str]]:
    """(cases, notes, where): the raw cases, the file's notes, and per case how to name it in errors."""
    try:
        text = _read(path, "cases").decode("utf-8-sig")  # size-limited, FIFO-safe, as every input reader; a BOM allowed
    except UnicodeDecodeError:
        _error(path, "is not UTF-8 text")
    if path.lower().endswith(".json") or text.lstrip().startswith(("{", "[")):
        try:
            document = json_text.loads(text)
        except json_text.DuplicateKey as e:
            _error(f"{path} {e.key}", "appears twice in the same object")
        except ValueError as e:
            _error(path, f"is not valid JSON ({e})")
        notes = []
        if isinstance(document, Mapping):
            note = document.get("note", document.get("notes"))
            if isinstance(note, str):
                notes = [note]
            elif isinstance(note, list):
                notes = [str(n) for n in note]
            if "cases" not in document:
                _error(f"{path} cases", "missing (expected {\"cases\": [...]} or a list of cases)")
            document = document["cases"]
        if not isinstance(document, list) or not document:
            _error(f"{path} cases", "must be a non-empty list of cases")
        for i, case in enumerate(document):
            if not isinstance(case, Mapping):
                _error(f"{path} cases[{i}]", "must be an object")
        return [dict(c) for c in document], notes, [f"{path} cases[{i}]" for i in range(len(document))]
    notes, lines = [], []
    for n, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped.startswith("#"):
            notes.append(stripped.lstrip("#").strip())
        elif stripped:
            lines.append((n, line))
    if not lines:
        _error(path, "has no header row (expected id,vehicle,cycle,measured_co2_g_per_km)")
    rows = list(csv.reader(io.StringIO("\n".join(line for _, line in lines))))
    header = [h.strip() for h in rows[0]]
    for i, h in enumerate(header):
        if h not in CASE_KEYS:
            _error(f"{path} line {lines[0][0]} column {h!r}", "unknown column; known: " + ", ".join(CASE_KEYS))
        if h in header[:i]:  # which of the two would be the case's value?
            _error(f"{path} line {lines[0][0]} column {h!r}", "appears twice in the header")
    cases, where = [], []
    for (line_no, _), cells in zip(lines[1:], rows[1:]):
        label = f"{path} row {len(cases) + 1} (line {line_no})"
        if len(cells) != len(header):
            _error(label, f"has {len(cells)} cells, the header has {len(header)}")
        cases.append({h: c.strip() for h, c in zip(header, cells)})
        where.append(label)
    if not cases:
        _error(path, "has a header but no cases")
    return cases, [n for n in notes if n], where


def _check_cases(cases: list[dict], where: list[str], base_dir: str | None) -> list[dict]:
    checked, ids = [], set()
    for case, label in zip(cases, where):
        unknown = [k for k in case if k not in CASE_KEYS]
        if unknown:
            _error(f"{label} {unknown[0]}", "unknown key; known: " + ", ".join(CASE_KEYS))
        for key in ("id", "vehicle", "measured_co2_g_per_km"):
            if _missing(case.get(key)):
                _error(f"{label} {key}", "missing")
        case_id = str(case["id"]).strip()
        if case_id in ids:
            _error(f"{label} id", f'"{case_id}" is used twice')
        ids.add(case_id)
        value = case["measured_co2_g_per_km"]
        try:
            measured = float(value)
        except (TypeError, ValueError):
            _error(f"{label} measured_co2_g_per_km", f"must be a number, got {value!r}")
        if not math.isfinite(measured) or measured <= 0:
            _error(f"{label} measured_co2_g_per_km", f"must be a positive number, got {value!r}")
        series = None if _missing(case.get("measured_series")) else str(case["measured_series"])
        if series is not None and base_dir is not None and not os.path.isabs(series):
            series = os.path.join(base_dir, series)
        if series is not None and not os.path.isfile(series):
            why = "not a regular file" if os.path.exists(series) else "No such file or directory"
            _error(f"{label} measured_series", f'cannot open "{series}" ({why})')
        group = None if _missing(case.get("group")) else str(case["group"])
        checked.append({"id": case_id, "measured_co2_g_per_km": measured, "measured_series": series, "group": group,
                        "run": {k: case.get(k) for k in _RUN_KEYS if k in case}, "label": label})
    # The run keys in the shape hes.batch needs, with this file's row names in errors.
    normalise_runs([c["run"] for c in checked], base_dir=base_dir,
                   field_of=lambda i, key: f"{checked[i]['label']} {key}".rstrip())
    return checked


def read_series(path: str) -> pd.DataFrame:
    """A measured series: time_s and engine_speed_rpm and/or engine_torque_nm ('#' comments)."""
    raw = _read(path, "measured_series")
    try:
        frame = pd.read_csv(io.BytesIO(raw), comment="#")
    except Exception as e:  # noqa: BLE001 - any unreadable file is one clear input error
        _error(f"{path}", f"is not a readable CSV file ({str(e).splitlines()[0]})")
    frame.columns = [str(c).strip() for c in frame.columns]
    if "time_s" not in frame.columns:
        _error(f"{path} time_s", "column missing")
    present = [c for c in SERIES_COLUMNS if c in frame.columns]
    if not present:
        _error(f"{path}", "needs a column engine_speed_rpm or engine_torque_nm")
    for c in ("time_s",) + tuple(present):
        values = pd.to_numeric(frame[c], errors="coerce")
        if values.isna().any() or not np.isfinite(values).all():
            row = int(np.flatnonzero(values.isna().to_numpy() | ~np.isfinite(values.to_numpy()))[0])
            _error(f"{path} row {row + 1} {c}", "must be a finite number")
        frame[c] = values.astype(float)
    if not (np.diff(frame["time_s"].to_numpy()) > 0).all():
        _error(f"{path} time_s", "must increase from row to row")
    return frame[["time_s"] + present]


# ----------------------------------------------------------------------------------------------

@dataclass
class Validation:
    """Results of a validation: the per-case table, the metrics and where they come from."""

    table: pd.DataFrame
    mae_percent: float | None
    r2: float | None
    r2_identity: float | None
    cases_ok: int
    cases_failed: int
    groups: dict
    notes: list
    source: str
    series: dict = field(default_factory=dict, repr=False)  # case id -> DataFrame (time_s, measured/simulated)

    @property
    def document(self) -> dict:
        return {
            "tool": {"name": "hes", "version": _core.version()},
            "cases_file": self.source,
            "notes": self.notes,
            "definitions": DEFINITIONS,
            "cases_ok": self.cases_ok,
            "cases_failed": self.cases_failed,
            "mae_percent": self.mae_percent,
            "r2": self.r2,
            "r2_identity": self.r2_identity,
            "mae_percent_by_group": self.groups,
            "cases": json.loads(self.table.to_json(orient="records")),
        }

    def markdown(self, images: Mapping[str, str] | None = None) -> str:
        def number(x, digits):
            return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"

        lines = ["# HES validation against measurements", ""]
        if self.notes:
            lines += ["Notes from the cases file:", ""] + [f"> {n}" for n in self.notes] + [""]
        lines += [f"Cases file: `{self.source}`; hes {_core.version()}.", "",
                  "| case | group | measured CO2 (g/km) | simulated CO2 (g/km) | relative error (%) |",
                  "|---|---|---:|---:|---:|"]
        for row in self.table.itertuples(index=False):
            if row.status == "ok":
                lines.append(f"| {row.id} | {row.group or ''} | {row.measured_co2_g_per_km:.1f} | "
                             f"{row.simulated_co2_g_per_km:.1f} | {row.relative_error_percent:+.1f} |")
            else:
                lines.append(f"| {row.id} | {row.group or ''} | {row.measured_co2_g_per_km:.1f} | failed: {row.error} | |")
        lines += ["", f"Mean absolute error: {number(self.mae_percent, 2)} % over {self.cases_ok} cases"
                  + (f" ({self.cases_failed} failed, not counted)" if self.cases_failed else "") + ".",
                  f"R^2 (squared Pearson correlation, the paper's Fig. 12 figure): {number(self.r2, 4)}; "
                  f"R^2 about the 1:1 line: {number(self.r2_identity, 4)}.", ""]
        if self.groups:
            lines += ["Mean absolute error by group: " + "; ".join(f"{g}: {v['mae_percent']:.2f} % ({v['cases']} case{'s' if v['cases'] != 1 else ''})"
                                                                   for g, v in self.groups.items()) + ".", ""]
        series_rows = self.table[self.table["series_points"].fillna(0) > 0]
        if len(series_rows):
            lines += ["| case | series points | engine speed RMSE (rpm) | engine torque RMSE (N m) |", "|---|---:|---:|---:|"]
            for row in series_rows.itertuples(index=False):
                lines.append(f"| {row.id} | {int(row.series_points)} | {number(row.engine_speed_rmse_rpm, 1)} | "
                             f"{number(row.engine_torque_rmse_nm, 1)} |")
            lines.append("")
        lines += ["Definitions:", ""] + [f"- `{k}`: {v}" for k, v in DEFINITIONS.items()] + [""]
        for title, name in (images or {}).items():
            lines += [f"![{title}]({name})", ""]
        return "\n".join(lines)

    def write(self, out_dir: os.PathLike | str, *, plots: bool = True) -> list[str]:
        """validation.csv, validation.json, validation.md and, with plots, correlation.png and one
        series_<id>.png per case with a measured series. Returns the paths written."""
        out_dir = os.fspath(out_dir)
        os.makedirs(out_dir, exist_ok=True)
        written = []
        path = os.path.join(out_dir, "validation.csv")
        self.table.to_csv(path, index=False)
        written.append(path)
        path = os.path.join(out_dir, "validation.json")
        with open(path, "w") as f:
            json.dump(self.document, f, indent=1)
            f.write("\n")
        written.append(path)
        images = {}
        if plots:
            images = _plots(self, out_dir)
            written += [os.path.join(out_dir, name) for name in images.values()]
        path = os.path.join(out_dir, "validation.md")
        with open(path, "w") as f:
            f.write(self.markdown(images))
        written.append(path)
        return written


def _safe_name(case_id: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in case_id)


def _plots(v: Validation, out_dir: str) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    images = {}
    ok = v.table[v.table["status"] == "ok"]
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    m, s = ok["measured_co2_g_per_km"].to_numpy(), ok["simulated_co2_g_per_km"].to_numpy()
    if len(ok):
        lo, hi = min(m.min(), s.min()) * 0.9, max(m.max(), s.max()) * 1.1
        ax.plot([lo, hi], [lo, hi], color="black", lw=1, label="1:1 (simulation = measurement)")
        ax.scatter(m, s, color="tab:blue", zorder=3, label="cases")
        if len(ok) <= 25:
            for case_id, x, y in zip(ok["id"], m, s):
                ax.annotate(str(case_id), (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
    r2 = "n/a" if v.r2 is None else f"{v.r2:.4f}"
    mae = "n/a" if v.mae_percent is None else f"{v.mae_percent:.2f} %"
    ax.set_title(f"CO2: simulation vs measurement\nMAE {mae}, R^2 {r2}", fontsize=10)
    ax.set_xlabel("measured CO2 (g/km)")
    ax.set_ylabel("simulated CO2 (g/km)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    if any("synthetic" in n.lower() for n in v.notes):
        ax.text(0.98, 0.02, "SYNTHETIC measurements", transform=ax.transAxes, ha="right", fontsize=8, color="tab:red")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "correlation.png"), dpi=110)
    plt.close(fig)
    images["CO2 correlation"] = "correlation.png"
    for case_id, frame in v.series.items():
        present = [c for c in SERIES_COLUMNS if "measured_" + c in frame.columns]
        fig, axes = plt.subplots(len(present), 1, figsize=(9, 2.6 * len(present)), sharex=True, squeeze=False)
        for ax, c in zip(axes[:, 0], present):
            ax.plot(frame["time_s"], frame["measured_" + c], lw=0.8, label="measured", color="black")
            ax.plot(frame["time_s"], frame["simulated_" + c], lw=0.8, label="simulated", color="tab:orange", alpha=0.85)
            ax.set_ylabel(c.replace("_", " ").replace("rpm", "(rpm)").replace(" nm", " (N m)"))
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
        axes[-1, 0].set_xlabel("time (s)")
        title = f"case {case_id}: engine speed and torque"
        if any("synthetic" in n.lower() for n in v.notes):
            title += " (SYNTHETIC measurement)"
        axes[0, 0].set_title(title, fontsize=10)
        fig.tight_layout()
        name = f"series_{_safe_name(case_id)}.png"
        fig.savefig(os.path.join(out_dir, name), dpi=100)
        plt.close(fig)
        images[f"Engine speed and torque, case {case_id}"] = name
    return images


def validate(cases: Any, *, workers: int | None = None, backend: str = "threads", scheduler: Any = None,
             base_dir: str | None = None, out: os.PathLike | str | None = None, plots: bool = True) -> Validation:
    """Simulates every case of `cases` (a cases file path, or a list of case dicts) through
    hes.batch and compares with the measurements. With `out`, writes the report there."""
    notes: list = []
    if isinstance(cases, (str, os.PathLike)):
        source = os.fspath(cases)
        raw, notes, where = _read_cases_file(source)
        base_dir = os.path.dirname(os.path.abspath(source)) if base_dir is None else base_dir
    elif isinstance(cases, pd.DataFrame):
        source = "python:dataframe"
        raw, where = cases.to_dict("records"), [f"cases[{i}]" for i in range(len(cases))]
    elif isinstance(cases, list):
        source = "python:list"
        for i, case in enumerate(cases):
            if not isinstance(case, Mapping):
                _error(f"cases[{i}]", "must be a mapping")
        raw, where = [dict(c) for c in cases], [f"cases[{i}]" for i in range(len(cases))]
    else:
        _error("cases", f"must be a cases file path or a list of cases, got {type(cases).__name__}")
    if not raw:
        _error("cases", "no cases")
    checked = _check_cases(raw, where, base_dir)

    runs = [dict(c["run"], run_id=c["id"]) for c in checked]
    results = batch(runs, workers=workers, backend=backend, scheduler=scheduler, base_dir=base_dir, progress=False)
    table = pd.DataFrame({
        "id": [c["id"] for c in checked],
        "group": [c["group"] for c in checked],
        "vehicle": results["vehicle"],
        "cycle": results["cycle"],
        "measured_co2_g_per_km": [c["measured_co2_g_per_km"] for c in checked],
        "simulated_co2_g_per_km": results["co2_g_per_km"] if "co2_g_per_km" in results else np.nan,
        "status": results["status"],
        "error": results["error"],
    })
    table["relative_error_percent"] = relative_errors_percent(table["measured_co2_g_per_km"], table["simulated_co2_g_per_km"])
    table["series_points"] = pd.array([None] * len(table), dtype="Int64")
    table["engine_speed_rmse_rpm"] = np.nan
    table["engine_torque_rmse_nm"] = np.nan

    series = {}
    specs = normalise_runs(runs, base_dir=base_dir)
    for i, (case, spec) in enumerate(zip(checked, specs)):
        if case["measured_series"] is None or table.at[i, "status"] != "ok":
            continue
        measured = read_series(case["measured_series"])
        # The same run as the batch's (prepared vehicle, variant), with its step table.
        steps = prepare(spec.vehicle, model=spec.model).simulate(
            spec.cycle, payload_fraction=spec.payload_fraction, passengers=spec.passengers, **dict(spec.overrides)).steps
        # Step k covers [t_k, t_k+1]; its engine state is plotted at the step's start time.
        frame = pd.DataFrame({"time_s": measured["time_s"]})
        for c in SERIES_COLUMNS:
            if c in measured.columns:
                simulated = np.interp(measured["time_s"], steps["time_s"], steps[c])
                frame["measured_" + c] = measured[c].to_numpy()
                frame["simulated_" + c] = simulated
                rmse = float(np.sqrt(np.mean((simulated - measured[c].to_numpy()) ** 2)))
                table.at[i, "engine_speed_rmse_rpm" if c == "engine_speed_rpm" else "engine_torque_rmse_nm"] = rmse
        table.at[i, "series_points"] = len(frame)
        series[case["id"]] = frame

    ok = table[table["status"] == "ok"]
    groups = {}
    for group, rows in ok.groupby("group", sort=False, dropna=True):
        groups[str(group)] = {"mae_percent": mean_absolute_error_percent(rows["measured_co2_g_per_km"],
                                                                         rows["simulated_co2_g_per_km"]),
                              "cases": len(rows)}
    validation = Validation(
        table=table,
        mae_percent=mean_absolute_error_percent(ok["measured_co2_g_per_km"], ok["simulated_co2_g_per_km"]) if len(ok) else None,
        r2=r_squared(ok["measured_co2_g_per_km"], ok["simulated_co2_g_per_km"]),
        r2_identity=r_squared_identity(ok["measured_co2_g_per_km"], ok["simulated_co2_g_per_km"]),
        cases_ok=len(ok), cases_failed=len(table) - len(ok), groups=groups, notes=notes, source=source, series=series)
    if out is not None:
        validation.write(out, plots=plots)
    return validation
