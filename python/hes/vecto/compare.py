"""HES against VECTO on VECTO's own runs (the paper's section 3.2 and Table 6, and beyond):
each VECTO run's actual speed, grade and gears over time (.vmod) become our cycle; the same
vehicle at the same mass is simulated in three configurations and compared run by run.

The road is VECTO's: its grade belongs to the distance VECTO's speed trace covers, so a run of
ours that falls behind the trace is given the grade of the road at its own position (fixed
point over the distance driven, `simulate_on_road`). Our g/km is over our own distance."""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _core
from ..api import simulate
from ..json_text import number_or_null
from . import files
from .importer import load_job

# name -> (model preset, model options): (1) the paper's HES; (2) VECTO-compatible options with
# our own shifting, with the HES shift rules or VECTO's shift strategy (polygons and traction
# interruption); (3) the same with VECTO's gear sequence imposed. Configuration 2 follows VECTO's
# trace by distance (trace_follow=distance): the .vmod is the speed of a distance-based run over
# its road, so where our own shifts leave us behind we drive the speed VECTO drove where we are,
# as VECTO's driver would have with those shifts, instead of losing that distance for good.
CONFIGURATIONS = {
    "hes_paper": ("paper", {"impose_gears": False}),
    "vecto_own_shifts": ("vecto", {"impose_gears": False, "trace_follow": "distance"}),
    "vecto_vecto_shifts": ("vecto", {"impose_gears": False, "shift_strategy": "vecto", "trace_follow": "distance"}),
    "vecto_gears": ("vecto", {"impose_gears": True}),
}
# `hes vecto compare --shift-strategy`: which shift strategy configuration 2 runs with.
CONFIGURATIONS_BY_SHIFT_STRATEGY = {
    "hes": ["hes_paper", "vecto_own_shifts", "vecto_gears"],
    "vecto": ["hes_paper", "vecto_vecto_shifts", "vecto_gears"],
    "both": ["hes_paper", "vecto_own_shifts", "vecto_vecto_shifts", "vecto_gears"],
}
# VECTO .vsum energy column -> our energy terms summed (3.0.1 signs: losses positive).
ENERGY_TERMS = {
    "Eair [kWh]": ("air_drag",),
    "Eroll [kWh]": ("rolling_resistance",),
    "Egrad [kWh]": ("grade",),
    "Eacc [kWh]": ("engine_inertia", "gearbox_inertia"),
    "Eaux [kWh]": ("auxiliaries",),
    "Ebrake [kWh]": ("brake",),
    "Etransm [kWh]": ("gearbox_loss", "axle_loss"),
    "Eretarder [kWh]": ("retarder_loss",),
    "EposICE [kWh]": ("engine_positive",),
    "EnegICE [kWh]": ("engine_negative",),
}
# Split of VECTO's Etransm, integrated from its modal data: .vmod column -> our energy term.
MODAL_TERMS = {"Ploss GB [kW]": "gearbox_loss", "Ploss Diff [kW]": "axle_loss"}
LOADING_KEYS = {"empty": "empty", "reference": "ref", "full": "full"}

# An energy term VECTO puts below this is noise for a percentage (VECTO's Eacc of a run is
# 0.0007 kWh, a difference of 0.001 kWh would read as +140 %): reported as n/a.
NEAR_ZERO_KWH = 0.05
# Our distance differing from VECTO's summary distance by more than this is warned about
# (VECTO's own bookkeeping accounts for 0.01-0.05 %, see docs/vecto.md).
DISTANCE_WARNING_PERCENT = 0.1
# A step counts as reduced speed in the comparison when our end speed is this far below the
# trace's. VECTO 3.0.1 writes v_act, acc and dt at 4 decimals, so the end speed we rebuild from
# them (v_act + acc dt / 2) is uncertain by up to about 3e-4 km/h, and where the trace rides the
# full-load curve our run ends a few such units low step after step (40 t Long Haul full with our
# shifts: 320 of the 331 steps the core flags are under 0.01 km/h low). 0.01 km/h is 30 times the
# rebuilding uncertainty and under 1.4 mm of distance per 0.5 s step; the core's own count (any
# deficit above 1e-6 m/s) is reported beside it.
REDUCED_SPEED_TOLERANCE_KMH = 0.01
# Reduced-speed time (beyond the tolerance) above this is warned about.
REDUCED_SPEED_WARNING_S = 1.0
# Fixed point of grade over distance: stop when the positions the grades were taken at and the
# positions then driven agree within this; at most this many simulations per run.
POSITION_TOLERANCE_M = 0.5
MAX_ROAD_ITERATIONS = 8


def _key(text: str) -> str:
    return re.sub(r"[^a-z0-9]", "", str(text).lower())


def _column(frame, prefix: str, path, required=True):
    for name in frame.columns:
        if _key(name).startswith(_key(prefix)):
            return frame[name].to_numpy(dtype=float)
    if required:
        files.fail(f"{files.file_name(path)}", f"no column {prefix!r}")
    return None


def cycle_from_vmod(vmod, source=None) -> dict:
    """VECTO modal data -> cycle columns at the step boundaries: VECTO steps have constant
    acceleration, time is the step's mid-point and v_act its mean speed (notes 1.12).

    Besides the cycle (time_s, speed_kmh, grade_percent by time, gear) it returns VECTO's road:
    `road_distance_m`, the distance VECTO's trace has covered at each boundary, and
    `road_altitude_m`, the altitude there (the step grades integrated over that distance).
    `grade_over_distance` takes the grade of this road between any two positions."""
    name = source or (vmod if not hasattr(vmod, "columns") else "vmod")
    frame = files.read_vmod(vmod) if not hasattr(vmod, "columns") else vmod
    dt_all = _column(frame, "dt", name, required=False)
    all_lines = np.asarray(frame.attrs.get("lines") or range(2, len(frame) + 2))  # file line of each row
    if len(all_lines) != len(frame):
        all_lines = np.arange(2, len(frame) + 2)
    kept = np.arange(len(frame))
    if dt_all is not None:  # steps shorter than the file's 4 decimals read as dt = 0: drop them
        kept = np.flatnonzero(dt_all > 0)
        frame = frame.iloc[kept]
    if len(frame) < 2:
        files.fail(files.file_name(name), "needs at least 2 steps with a duration")
    time = _column(frame, "time", name)
    dt = _column(frame, "dt", name, required=False)
    if dt is None:  # VECTO 2.2: 1 Hz
        dt = np.ones_like(time)
    v_act = _column(frame, "v_act", name) / 3.6
    acc = _column(frame, "acc", name)
    grade = _column(frame, "grad", name)
    gear = _column(frame, "Gear", name)
    lines = all_lines[kept]
    for label, values in (("time", time), ("dt", dt), ("v_act", v_act), ("acc", acc), ("grad", grade), ("Gear", gear)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            files.fail(f"{files.file_name(name)}: row {lines[bad[0]]}, column {label}", "empty or not a number")
    bad = np.flatnonzero((gear < 0) | (gear != np.floor(gear)) | (gear > 32))
    if bad.size:
        files.fail(f"{files.file_name(name)}: row {lines[bad[0]]}, column Gear", f"must be a whole number in [0, 32], got {gear[bad[0]]:g}")
    start = time[0] - dt[0] / 2
    t = np.concatenate([[start], start + np.cumsum(dt)])
    v_end = np.maximum(0.0, v_act + acc * dt / 2)
    v0 = max(0.0, v_act[0] - acc[0] * dt[0] / 2)
    speed = np.concatenate([[v0], v_end])
    # VECTO's road as its run saw it: each step's grade over the distance its trace covers there
    # (the same mean-speed distance our core steps with).
    step_m = 0.5 * (speed[:-1] + speed[1:]) * dt
    road = np.concatenate([[0.0], np.cumsum(step_m)])
    altitude = np.concatenate([[0.0], np.cumsum(step_m * grade / 100)])
    return {"time_s": t, "speed_kmh": speed * 3.6, "grade_percent": np.append(grade, grade[-1]),
            "gear": np.append(gear, gear[-1]).astype(float),
            "road_distance_m": road, "road_altitude_m": altitude, "vmod_lines": lines}


# Following by distance, a vehicle that is behind when the trace comes to rest still has road
# to cover; a trace step at rest longer than this is cut into pieces of at most this length, so
# the vehicle can complete its approach and then stand (in one 59 s step it would roll on at a
# crawl, the step's mean speed times its length: tens of metres).
REST_STEP_S = 0.5


def split_rest_steps(cycle: dict, longest_s: float = REST_STEP_S) -> dict:
    """cycle_from_vmod's cycle with every step at rest (speed 0 at both ends) longer than
    longest_s cut into equal pieces of at most longest_s: the same trace, grade, gear and road."""
    t, v = np.asarray(cycle["time_s"], float), np.asarray(cycle["speed_kmh"], float)
    dt = np.diff(t)
    pieces = np.where((v[:-1] <= 0) & (v[1:] <= 0) & (dt > longest_s), np.ceil(dt / longest_s - 1e-9), 1).astype(int)
    if np.all(pieces == 1):
        return cycle
    step = np.repeat(np.arange(len(dt)), pieces)                  # the original step of each new step
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    frac = (np.arange(len(step)) - first[step] + 1) / pieces[step]  # end of each piece within its step
    out = dict(cycle)
    out["time_s"] = np.concatenate([[t[0]], t[step] + frac * dt[step]])
    out["speed_kmh"] = np.concatenate([[v[0]], np.where(frac >= 1, v[step + 1], 0.0)])
    for key in ("road_distance_m", "road_altitude_m"):
        out[key] = np.concatenate([[cycle[key][0]], np.asarray(cycle[key], float)[step + 1]])
    for key in ("grade_percent", "gear"):
        values = np.asarray(cycle[key], float)
        out[key] = np.append(values[step], values[-1])
    if "vmod_lines" in cycle:
        out["vmod_lines"] = np.asarray(cycle["vmod_lines"])[step]
    return out


def gear_agreement_percent(steps, cycle: dict) -> float:
    """Share of the time (step durations) our gear equals VECTO's .vmod gear in the same step
    (gear 0, neutral or at rest, counts like any gear)."""
    ours = steps["gear"].to_numpy()
    theirs = np.asarray(cycle["gear"], dtype=float)[:len(ours)]
    dt = steps["step_duration_s"].to_numpy()
    return float(100.0 * dt[ours == theirs].sum() / dt.sum()) if dt.sum() > 0 else float("nan")


def grade_over_distance(cycle: dict, start_m, end_m) -> np.ndarray:
    """Grade [%] of VECTO's road (cycle_from_vmod) for steps driven from start_m to end_m [m]:
    the altitude change over the distance, as the core takes grade from altitude; a step that
    does not move gets the grade of the road just ahead; a step that lies exactly on the trace's
    own step (within 1 cm at both ends) gets that step's grade unchanged."""
    road, altitude = cycle["road_distance_m"], cycle["road_altitude_m"]
    own = np.asarray(cycle["grade_percent"], dtype=float)[:len(road) - 1]
    start_m, end_m = np.asarray(start_m, dtype=float), np.asarray(end_m, dtype=float)
    n = len(start_m)
    ds = end_m - start_m
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = 100 * (np.interp(end_m, road, altitude) - np.interp(start_m, road, altitude)) / ds
    moving = np.flatnonzero(np.diff(road) > 0)  # trace steps that cover distance
    if moving.size:
        ahead = np.clip(np.searchsorted(road[moving + 1], start_m, side="right"), 0, moving.size - 1)
        still = own[moving[ahead]]
    else:
        still = np.zeros(n)
    grade = np.where(ds > 1e-6, mean, still)
    on_trace = (np.abs(start_m - road[:n]) <= 0.01) & (np.abs(end_m - road[1:n + 1]) <= 0.01)
    return np.where(on_trace, own[:n], grade)


@dataclass
class RoadRun:
    """One simulation on VECTO's road: the result, how many simulations the grade-over-distance
    fixed point took, and the largest gap left between where the grade was taken and where we drove."""
    result: object
    iterations: int
    position_residual_m: float
    converged: bool


def simulate_on_road(vehicle, cycle: dict, **kwargs) -> RoadRun:
    """hes.simulate on a cycle from cycle_from_vmod, the grade taken by distance: the first run
    takes the grade at the trace's positions; while the positions then driven differ from those
    by more than POSITION_TOLERANCE_M, the grade is taken again at the positions driven."""
    columns = {k: cycle[k] for k in ("time_s", "speed_kmh", "gear") if k in cycle}
    grade = np.asarray(cycle["grade_percent"], dtype=float)
    taken_at = np.asarray(cycle["road_distance_m"], dtype=float)[1:]
    for iteration in range(1, MAX_ROAD_ITERATIONS + 1):
        result = simulate(vehicle, {**columns, "grade_percent": grade}, **kwargs)
        end_m = result.steps["distance_m"].to_numpy()
        residual = float(np.max(np.abs(end_m - taken_at)))
        if residual <= POSITION_TOLERANCE_M:
            return RoadRun(result, iteration, residual, True)
        start_m = np.concatenate([[0.0], end_m[:-1]])
        step_grade = grade_over_distance(cycle, start_m, end_m)
        grade = np.append(step_grade, step_grade[-1])
        taken_at = end_m
    return RoadRun(result, MAX_ROAD_ITERATIONS, residual, False)


@dataclass
class RunComparison:
    vehicle: str
    mission: str
    loading: str
    mass_kg: float
    vecto_co2_g_per_km: float
    co2_g_per_km: dict = field(default_factory=dict)        # configuration -> ours, over our own distance
    co2_g_per_vecto_km: dict = field(default_factory=dict)  # configuration -> our grams over VECTO's distance
    co2_g: dict = field(default_factory=dict)
    energy_kwh: dict = field(default_factory=dict)          # configuration -> {vsum column: ours}
    vecto_energy_kwh: dict = field(default_factory=dict)    # vsum column -> VECTO's
    distance_km: dict = field(default_factory=dict)         # configuration -> distance we drove
    vecto_distance_km: float = 0.0                          # the .vsum's distance
    vecto_trace_distance_km: float = 0.0                    # the distance VECTO's speed trace covers
    reduced_speed_time_s: dict = field(default_factory=dict)   # beyond REDUCED_SPEED_TOLERANCE_KMH
    reduced_speed_steps: dict = field(default_factory=dict)    # beyond REDUCED_SPEED_TOLERANCE_KMH
    core_reduced_speed_steps: dict = field(default_factory=dict)  # the core's own count (1e-6 m/s)
    max_speed_deficit_kmh: dict = field(default_factory=dict)
    road_iterations: dict = field(default_factory=dict)     # simulations of the grade-over-distance fixed point
    road_position_residual_m: dict = field(default_factory=dict)
    gear_agreement_percent: dict = field(default_factory=dict)  # configuration -> % of time in VECTO's .vmod gear
    steps: dict = field(default_factory=dict, repr=False)   # configuration -> per-step DataFrame
    vmod: object = field(default=None, repr=False)

    def error_percent(self, config: str) -> float:
        return 100.0 * (self.co2_g_per_km[config] - self.vecto_co2_g_per_km) / self.vecto_co2_g_per_km

    def distance_difference_percent(self, config: str) -> float:
        return 100.0 * (self.distance_km[config] - self.vecto_distance_km) / self.vecto_distance_km

    def warnings(self) -> list:
        out = []
        for c in self.distance_km:
            diff = self.distance_difference_percent(c)
            if abs(diff) > DISTANCE_WARNING_PERCENT:
                out.append(f"{self.mission} {self.loading}, {c}: distance {self.distance_km[c]:.3f} km differs from "
                           f"VECTO's {self.vecto_distance_km:.3f} km by {diff:+.2f} % (over {DISTANCE_WARNING_PERCENT} %)")
            if self.reduced_speed_time_s[c] > REDUCED_SPEED_WARNING_S:
                out.append(f"{self.mission} {self.loading}, {c}: {self.reduced_speed_time_s[c]:.1f} s below VECTO's trace "
                           f"by more than {REDUCED_SPEED_TOLERANCE_KMH} km/h (up to {self.max_speed_deficit_kmh[c]:.2f} km/h)")
            if not self.road_position_residual_m[c] <= POSITION_TOLERANCE_M:
                out.append(f"{self.mission} {self.loading}, {c}: grade over distance did not settle in {MAX_ROAD_ITERATIONS} "
                           f"runs (positions differ by up to {self.road_position_residual_m[c]:.1f} m)")
        return out


def energy_difference(ours: float, vecto: float):
    """Percent difference, or None when VECTO's value is below NEAR_ZERO_KWH (noise)."""
    return 100 * (ours - vecto) / abs(vecto) if abs(vecto) >= NEAR_ZERO_KWH else None


@dataclass
class Comparison:
    job: str
    vecto_version: str
    runs: list
    excluded: list = field(default_factory=list)  # {"job", "cycle", "loading_kg", "reason"} per VECTO run not compared
    inputs: list = field(default_factory=list, repr=False)  # every file read (job, components, .vsum, .vmod)

    @property
    def configurations(self) -> list:
        return list(self.runs[0].co2_g_per_km) if self.runs else []

    def mean_absolute_error_percent(self, config: str) -> float:
        return float(np.mean([abs(r.error_percent(config)) for r in self.runs]))

    def max_absolute_error_percent(self, config: str) -> float:
        return float(np.max([abs(r.error_percent(config)) for r in self.runs]))

    def r_squared(self, config: str) -> float:
        vecto = np.array([r.vecto_co2_g_per_km for r in self.runs])
        ours = np.array([r.co2_g_per_km[config] for r in self.runs])
        total = np.sum((vecto - vecto.mean()) ** 2)
        return float(1 - np.sum((vecto - ours) ** 2) / total) if total > 0 else float("nan")

    def warnings(self) -> list:
        return [w for r in self.runs for w in r.warnings()]

    def table(self) -> str:
        """The Table-6-style comparison, distance and reduced speed per run, warnings, excluded
        VECTO runs and, per run, the energy terms side by side."""
        configs = self.configurations
        lines = [f"HES vs VECTO {self.vecto_version}: {self.job}", "",
                 "| vehicle | cycle | loading | mass [kg] | VECTO CO2 [g/km] | " + " | ".join(f"{c} [g/km] | err [%]" for c in configs) + " |",
                 "|---|---|---|---|---|" + "---|---|" * len(configs)]
        for r in self.runs:
            cells = " | ".join(f"{r.co2_g_per_km[c]:.2f} | {r.error_percent(c):+.2f}" for c in configs)
            lines.append(f"| {r.vehicle} | {r.mission} | {r.loading} | {r.mass_kg:.0f} | {r.vecto_co2_g_per_km:.2f} | {cells} |")
        lines.append("")
        for c in configs:
            agreement = np.mean([r.gear_agreement_percent.get(c, np.nan) for r in self.runs])
            r2 = self.r_squared(c)
            r2_text = f"{r2:.5f}" if math.isfinite(r2) else "n/a (fewer than 2 distinct VECTO values)"
            lines.append(f"{c}: mean absolute error {self.mean_absolute_error_percent(c):.3f} %, "
                         f"max {self.max_absolute_error_percent(c):.3f} %, R^2 {r2_text}, "
                         f"in VECTO's gear {agreement:.1f} % of the time")
        lines += ["", "g/km over our own distance driven; VECTO's over its .vsum distance.", "",
                  f"distance [km] and reduced-speed time [s] (steps more than {REDUCED_SPEED_TOLERANCE_KMH} km/h below "
                  "VECTO's trace)", "",
                  "| cycle | loading | VECTO .vsum [km] | VECTO trace [km] | " + " | ".join(f"{c} [km] | diff [%] | reduced [s]" for c in configs) + " |",
                  "|---|---|---|---|" + "---|---|---|" * len(configs)]
        for r in self.runs:
            cells = " | ".join(f"{r.distance_km[c]:.3f} | {r.distance_difference_percent(c):+.3f} | {r.reduced_speed_time_s[c]:.1f}"
                               for c in configs)
            lines.append(f"| {r.mission} | {r.loading} | {r.vecto_distance_km:.3f} | {r.vecto_trace_distance_km:.3f} | {cells} |")
        warnings = self.warnings()
        lines.append("")
        lines += [f"WARNING: {w}" for w in warnings] or ["no warnings: every distance within "
                                                         f"{DISTANCE_WARNING_PERCENT} % of VECTO's, no reduced-speed time over {REDUCED_SPEED_WARNING_S:g} s"]
        for e in self.excluded:
            lines.append(f"EXCLUDED: VECTO run {e['job']} ({e['cycle']}, {e['loading_kg']} kg loading): {e['reason']}")
        for r in self.runs:
            lines += ["", f"energy [kWh], {r.mission} {r.loading}",
                      "| term | VECTO | " + " | ".join(f"{c} | diff [%]" for c in configs) + " |",
                      "|---|---|" + "---|---|" * len(configs)]
            for term, vecto in r.vecto_energy_kwh.items():
                cells = []
                for c in configs:
                    ours = r.energy_kwh[c][term]
                    diff = energy_difference(ours, vecto)
                    cells.append(f"{ours:.3f} | " + (f"{diff:+.2f}" if diff is not None else f"n/a (< {NEAR_ZERO_KWH} kWh)"))
                lines.append(f"| {term.replace(' [kWh]', '')} | {vecto:.3f} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        configs = self.configurations
        return {
            "job": self.job, "vecto_version": self.vecto_version,
            "configurations": {c: {"model": CONFIGURATIONS[c][0], "options": CONFIGURATIONS[c][1]} for c in configs},
            "co2_g_per_km_basis": "our grams over our own distance driven; co2_g_per_vecto_km: our grams over VECTO's .vsum distance",
            "reduced_speed_tolerance_kmh": REDUCED_SPEED_TOLERANCE_KMH,
            "near_zero_kwh": NEAR_ZERO_KWH,
            "summary": {c: {"mean_absolute_error_percent": self.mean_absolute_error_percent(c),
                            "max_absolute_error_percent": self.max_absolute_error_percent(c),
                            # null, not NaN (no JSON number), where undefined: one run, or VECTO's equal
                            "r_squared": number_or_null(self.r_squared(c))} for c in configs},
            "warnings": self.warnings(),
            "excluded": self.excluded,
            "runs": [{"vehicle": r.vehicle, "mission": r.mission, "loading": r.loading, "mass_kg": r.mass_kg,
                      "vecto_co2_g_per_km": r.vecto_co2_g_per_km, "co2_g_per_km": r.co2_g_per_km,
                      "co2_g_per_vecto_km": r.co2_g_per_vecto_km, "co2_g": r.co2_g,
                      "error_percent": {c: r.error_percent(c) for c in configs},
                      "vecto_energy_kwh": r.vecto_energy_kwh, "energy_kwh": r.energy_kwh,
                      "energy_difference_percent": {c: {t: energy_difference(r.energy_kwh[c][t], v)
                                                        for t, v in r.vecto_energy_kwh.items()} for c in configs},
                      "distance_km": r.distance_km, "vecto_distance_km": r.vecto_distance_km,
                      "vecto_trace_distance_km": r.vecto_trace_distance_km,
                      "distance_difference_percent": {c: r.distance_difference_percent(c) for c in configs},
                      "gear_agreement_percent": dict(r.gear_agreement_percent),
                      "reduced_speed_time_s": r.reduced_speed_time_s, "reduced_speed_steps": r.reduced_speed_steps,
                      "core_reduced_speed_steps": r.core_reduced_speed_steps,
                      "max_speed_deficit_kmh": r.max_speed_deficit_kmh,
                      "road_iterations": r.road_iterations, "road_position_residual_m": r.road_position_residual_m,
                      "warnings": r.warnings()} for r in self.runs],
        }


def _vmod_row(reason: str, cycle: dict, path) -> str:
    """'x.vmod: row N' for a core cycle error "..., row K" (K: cycle sample, 1-based): the sample
    ends the step of .vmod data row K - 1."""
    found = re.search(r"row (\d+)", reason)
    lines = cycle.get("vmod_lines")
    if not found or lines is None or not len(lines):
        return files.file_name(path)
    return f"{files.file_name(path)}: row {lines[min(len(lines) - 1, max(0, int(found.group(1)) - 2))]}"


def _find_vmod(results_dir: Path, job_stem: str, mission: str, loading: str):
    want_mission, want_loading = _key(mission), LOADING_KEYS[loading]
    for path in sorted(results_dir.glob("*.vmod")):
        name = _key(path.stem[len(job_stem):] if path.stem.startswith(job_stem) else path.stem)
        if name.startswith(want_mission) and want_loading in name[len(want_mission):]:
            return path
    return None


def _vecto_energy(row: dict, version_22: bool) -> dict:
    out = {}
    for column in ENERGY_TERMS:
        value = row.get(column)
        if not isinstance(value, float):
            continue
        if version_22 and column not in ("EposICE [kWh]", "EnegICE [kWh]"):
            if column == "Eacc [kWh]":
                continue  # 2.2's Eacc is the vehicle's acceleration work, not rotating inertia
            value = -value  # 2.2: energy put into the vehicle is positive, losses negative
        out[column] = float(value)
    return out


def _result_problem(row: dict, where: str):
    """Why a .vsum row is no result to compare with (None when it is one): a Status other than
    Success (3.0.1 writes e.g. Aborted with the error), or empty results. A result cell that
    holds text other than VECTO's "-" is bad input (hes.InputError naming row and column)."""
    for column, value in row.items():
        if column in ("CO2 [g/km]", "distance [km]", "Loading [kg]", "Mass [kg]", *ENERGY_TERMS) \
                and isinstance(value, str) and value != "-":
            files.fail(f"{where}, column {column}", f"not a number: {files.show(value)}")
    status = row.get("Status")
    if status is not None and str(status) != "Success":
        return f"VECTO status {files.show(status, 80)}"
    for column in ("CO2 [g/km]", "distance [km]", "Loading [kg]", "Mass [kg]"):
        value = row.get(column)
        if not isinstance(value, float):
            return f"no {column} result (got {'no such column' if column not in row else 'an empty cell' if value is None else repr(value)})"
    if not row["distance [km]"] > 0 or not row["CO2 [g/km]"] > 0:
        return f"no result (distance {row['distance [km]']:g} km, CO2 {row['CO2 [g/km]']:g} g/km)"
    return None


def compare(job_path, results_dir, declaration_dir=None, configurations=None, *, allow_outside_refs=False) -> Comparison:
    """Every VECTO run of the results folder's .vsum, simulated on its .vmod trace in each
    configuration. VECTO runs that are no result (aborted, empty) or lack a .vmod are listed in
    `excluded` with the reason; bad input raises hes.InputError."""
    job_path, results_dir = Path(job_path), Path(results_dir)
    if not results_dir.is_dir():
        files.fail(str(results_dir), "results folder not found")
    configs = list(configurations or CONFIGURATIONS_BY_SHIFT_STRATEGY["hes"])  # the four on request
    unknown = [c for c in configs if c not in CONFIGURATIONS]
    if unknown:
        files.fail("configurations", f"unknown {unknown[0]!r} (known: {', '.join(CONFIGURATIONS)})")
    vsum = files.find_vsum(results_dir, job_path)  # the one named after the job, else the only one
    runs = {(r.mission, r.loading): r for r in load_job(job_path, declaration_dir, allow_outside_refs=allow_outside_refs)}
    header, _ = files.read_csv_cells(vsum, comments=False)
    rows = files.read_vsum(vsum)
    for column in ("Cycle [-]",):
        if rows and column not in rows[0]:
            files.fail(vsum.name, f"no column {column!r}")
    version_22 = files.vsum_version(header, rows) == "2.2"
    # What differs between the VECTO versions that wrote the results: the CO2 basis (notes 4.9),
    # and 2.2's 1 Hz steps evaluate the driveline at the step's mean speed, 3.0.1 at its end
    # speed (notes 7.3; for 2.2 inferred from its results, which the mean-speed scheme matches).
    version_options = {"co2": "vecto_2.2", "step": "mean_speed"} if version_22 else {"co2": "vecto_3.0.1"}

    # Every input read and checked before the first simulation.
    todo, excluded = [], []
    for line, row in enumerate(rows, 2):
        label = {"job": str(row.get("Job [-]", f"row {line}")), "cycle": str(row.get("Cycle [-]")),
                 "loading_kg": row.get("Loading [kg]")}
        problem = _result_problem(row, f"{vsum.name}: row {line}")
        if problem:
            excluded.append({**label, "reason": problem})
            continue
        mission_key = _key(str(row["Cycle [-]"]).rsplit(".", 1)[0])
        candidates = [r for (m, _), r in runs.items() if _key(m) == mission_key]
        if not candidates:
            files.fail(f"{vsum.name}: row {line}, column Cycle", f"mission {str(row['Cycle [-]'])[:80]!r} is not in the job's segment")
        loading_kg = row["Loading [kg]"]
        run = min(candidates, key=lambda r: abs(r.payload_kg - loading_kg))
        vmod_path = _find_vmod(results_dir, job_path.stem, run.mission, run.loading)
        if vmod_path is None:
            excluded.append({**label, "reason": f"no .vmod for {run.mission} {run.loading} loading"})
            continue
        frame = files.read_vmod(vmod_path)
        cycle = cycle_from_vmod(frame, vmod_path)
        # A gear the job's box does not have: VECTO's results of another gearbox (named by its file line).
        gears, count = _column(frame, "Gear", vmod_path), len(run.vehicle["gearbox"]["gears"])
        bad = np.flatnonzero(gears > count)
        if bad.size:
            lines = frame.attrs.get("lines") or list(range(2, len(frame) + 2))
            files.fail(f"{files.file_name(vmod_path)}: row {lines[bad[0]]}, column Gear",
                       f"gear {gears[bad[0]]:g}, but the job's gearbox has {count} gears (results of another gearbox?)")
        todo.append((row, run, vmod_path, frame, cycle))
    if not todo:
        first = f"{len(excluded)} excluded, the first {excluded[0]['cycle']} {excluded[0]['loading_kg']} kg: " \
                f"{excluded[0]['reason']}" if excluded else "the .vsum has no rows"
        files.fail(str(results_dir), f"no VECTO run to compare with ({first})")

    compared = []
    for row, run, vmod_path, frame, cycle in todo:
        loading_kg = row["Loading [kg]"]
        vehicle = json.loads(json.dumps(run.vehicle))
        if abs(run.payload_kg - loading_kg) > 1.0:
            # VECTO 2.2 caps the reference load at the full payload: simulate VECTO's mass.
            vehicle["vehicle"]["max_payload_kg"] = max(vehicle["vehicle"]["max_payload_kg"], loading_kg)
            vehicle["vehicle"]["payload_fraction"] = loading_kg / vehicle["vehicle"]["max_payload_kg"]
        category = vehicle["vehicle"]["category"].replace("_", " ")
        result = RunComparison(f"class {run.hdv_class} {category}", run.mission, run.loading,
                               row["Mass [kg]"] + loading_kg, row["CO2 [g/km]"],
                               vecto_energy_kwh=_vecto_energy(row, version_22),
                               vecto_distance_km=row["distance [km]"],
                               vecto_trace_distance_km=float(cycle["road_distance_m"][-1]) / 1000, vmod=frame)
        step_s = _column(frame, "dt", vmod_path, required=False)
        step_s = np.ones(len(frame)) if step_s is None else step_s
        for column, term in MODAL_TERMS.items():
            if column in frame.columns:
                result.vecto_energy_kwh[f"{column.split(' [')[0]} (vmod) [kWh]"] = float(np.nansum(frame[column] * step_s) / 3600)
        for c in configs:
            model, options = CONFIGURATIONS[c]
            if model == "vecto":
                options = {**options, **version_options}
            run_cycle = split_rest_steps(cycle) if options.get("trace_follow") == "distance" else cycle
            try:
                road_run = simulate_on_road(vehicle, run_cycle, whtc_weights_outside_phases=run.whtc_weights, model=model, model_options=options)
            except _core.InputError as e:  # the cycle built from the .vmod: name the .vmod and its row
                if not e.field.startswith("cycle"):
                    raise
                files.fail(_vmod_row(e.reason, run_cycle, vmod_path), f"{e.reason} (checked as HES {e.field})")
            sim = road_run.result
            energy = sim.summary["energy_kwh"]
            result.co2_g[c] = sim.summary["co2_g"]
            result.distance_km[c] = sim.summary["distance_km"]
            result.co2_g_per_km[c] = sim.summary["co2_g"] / sim.summary["distance_km"]
            result.co2_g_per_vecto_km[c] = sim.summary["co2_g"] / result.vecto_distance_km
            steps = sim.steps
            deficit = (steps["target_speed_kmh"] - steps["speed_kmh"]).to_numpy()
            low = deficit > REDUCED_SPEED_TOLERANCE_KMH
            result.reduced_speed_time_s[c] = float(steps["step_duration_s"].to_numpy()[low].sum())
            result.reduced_speed_steps[c] = int(low.sum())
            result.core_reduced_speed_steps[c] = int(sim.summary["reduced_speed"]["steps"])
            result.max_speed_deficit_kmh[c] = float(max(0.0, deficit.max()))
            result.road_iterations[c] = road_run.iterations
            result.road_position_residual_m[c] = road_run.position_residual_m
            result.energy_kwh[c] = {col: sum(energy[t] for t in terms) for col, terms in ENERGY_TERMS.items()
                                    if col in result.vecto_energy_kwh}
            for column, term in MODAL_TERMS.items():
                key = f"{column.split(' [')[0]} (vmod) [kWh]"
                if key in result.vecto_energy_kwh:
                    result.energy_kwh[c][key] = energy[term]
            result.gear_agreement_percent[c] = gear_agreement_percent(steps, run_cycle)
            result.steps[c] = steps
        compared.append(result)
    inputs = [p for r in runs.values() for p in r.sources] + [vsum] + [v for _, _, v, _, _ in todo]
    return Comparison(job_path.name, "2.2" if version_22 else "3.0.1", compared, excluded, list(dict.fromkeys(map(str, inputs))))



def _plot_items(comparison: Comparison, out: Path) -> list:
    """Per run, like the paper's Fig. 13 and 14: engine power and cumulative fuel over time, as
    (path, write) pairs for hes.outputs.write_all (each figure drawn into the file it is given)."""
    try:
        import matplotlib
    except ImportError:
        files.fail("plots", "need matplotlib (pip install matplotlib), or pass --no-plots")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def draw(r, tmp):
        vmod = r.vmod
        t = _column(vmod, "time", "vmod")
        dt = _column(vmod, "dt", "vmod", required=False)
        dt = np.ones_like(t) if dt is None else dt
        fig, (ax_p, ax_f) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
        try:
            ax_p.plot(t, _column(vmod, "Pe_eng", "vmod"), lw=0.6, color="k", label=f"VECTO {comparison.vecto_version}")
            ax_f.plot(t, np.cumsum(_column(vmod, "FC-Map", "vmod") * dt / 3600.0) / 1000, color="k", label="VECTO (FC-Map)")
            for c, steps in r.steps.items():
                mid = steps["time_s"] - steps["step_duration_s"] / 2
                ax_p.plot(mid, steps["engine_kw"], lw=0.5, alpha=0.8, label=c)
                ax_f.plot(mid, np.cumsum(steps["fuel_map_rate_g_per_s"] * steps["step_duration_s"]) / 1000, label=c)
            ax_p.set_ylabel("engine power [kW]")
            ax_f.set_ylabel("cumulative fuel [kg]")
            ax_f.set_xlabel("time [s]")
            ax_p.legend(loc="upper right", fontsize=7)
            ax_f.legend(loc="upper left", fontsize=7)
            ax_p.set_title(f"{comparison.job}: {r.mission}, {r.loading} loading ({r.mass_kg:.0f} kg)")
            fig.tight_layout()
            with open(tmp, "wb") as f:
                fig.savefig(f, dpi=110, format="png")
                f.flush()
        finally:
            plt.close(fig)

    return [(out / f"{r.mission}_{r.loading}.png", lambda tmp, r=r: draw(r, tmp)) for r in comparison.runs]


def plot(comparison: Comparison, out_dir) -> list[Path]:
    """Per run, like the paper's Fig. 13 and 14: engine power and cumulative fuel over time,
    written all or nothing (hes.outputs.write_all)."""
    from ..outputs import write_all

    out = files.check_out_dir(out_dir)
    items = _plot_items(comparison, out)
    _check_not_inputs(comparison, [p for p, _ in items])
    write_all(items)
    return [p for p, _ in items]


def _check_not_inputs(comparison: Comparison, paths) -> None:
    for path in paths:
        files.check_not_input(path, comparison.inputs)


def write_report(comparison: Comparison, out_dir, plots: bool = True) -> list[Path]:
    """comparison.md, comparison.json and (plots) one figure per run, all or nothing
    (docs/robustness.md rule 3): every file to a temporary first (checked write, flush, fsync),
    then renamed, the figures first and comparison.json and comparison.md last. A failed write
    (OutputError, exit 4) leaves the folder as it was; an output that would replace an input
    (the job's files, the .vsum, a .vmod) is refused before anything is written."""
    from ..outputs import text_writer, write_all

    out = files.check_out_dir(out_dir)
    items = _plot_items(comparison, out) if plots else []
    items += [(out / "comparison.json", text_writer(json.dumps(comparison.to_dict(), indent=1) + "\n")),
              (out / "comparison.md", text_writer(comparison.table()))]
    _check_not_inputs(comparison, [p for p, _ in items])
    write_all(items)
    return [out / "comparison.md", out / "comparison.json"] + [p for p, _ in items[:-2]]
