"""HES against VECTO on VECTO's own runs (the paper's section 3.2 and Table 6, and beyond):
each VECTO run's actual speed, grade and gears over time (.vmod) become our cycle; the same
vehicle at the same mass is simulated in three configurations and compared run by run."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _core
from ..api import simulate
from . import files
from .importer import load_job

# name -> (model preset, model options): (1) the paper's HES; (2) VECTO-compatible options with
# our shift strategy; (3) the same with VECTO's gear sequence imposed.
CONFIGURATIONS = {
    "hes_paper": ("paper", {"impose_gears": False}),
    "vecto_own_shifts": ("vecto", {"impose_gears": False}),
    "vecto_gears": ("vecto", {"impose_gears": True}),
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


def _key(text: str) -> str:
    return re.sub(r"[^a-z0-9]", "", str(text).lower())


def _column(frame, prefix: str, path, required=True):
    for name in frame.columns:
        if _key(name).startswith(_key(prefix)):
            return frame[name].to_numpy(dtype=float)
    if required:
        _core.raise_input_error(f"{files.file_name(path)}", f"no column {prefix!r}")
    return None


def cycle_from_vmod(vmod) -> dict:
    """VECTO modal data -> cycle columns at the step boundaries: VECTO steps have constant
    acceleration, time is the step's mid-point and v_act its mean speed (notes 1.12)."""
    frame = files.read_vmod(vmod) if not hasattr(vmod, "columns") else vmod
    dt_all = _column(frame, "dt", vmod, required=False)
    if dt_all is not None:  # steps shorter than the file's 4 decimals read as dt = 0: drop them
        frame = frame[dt_all > 0]
    time = _column(frame, "time", vmod)
    dt = _column(frame, "dt", vmod, required=False)
    if dt is None:  # VECTO 2.2: 1 Hz
        dt = np.ones_like(time)
    v_act = _column(frame, "v_act", vmod) / 3.6
    acc = _column(frame, "acc", vmod)
    grade = _column(frame, "grad", vmod)
    gear = _column(frame, "Gear", vmod)
    start = time[0] - dt[0] / 2
    t = np.concatenate([[start], start + np.cumsum(dt)])
    v_end = np.maximum(0.0, v_act + acc * dt / 2)
    v0 = max(0.0, v_act[0] - acc[0] * dt[0] / 2)
    speed = np.concatenate([[v0], v_end]) * 3.6
    return {"time_s": t, "speed_kmh": speed, "grade_percent": np.append(grade, grade[-1]),
            "gear": np.append(gear, gear[-1]).astype(float)}


@dataclass
class RunComparison:
    vehicle: str
    mission: str
    loading: str
    mass_kg: float
    vecto_co2_g_per_km: float
    co2_g_per_km: dict = field(default_factory=dict)       # configuration -> ours
    energy_kwh: dict = field(default_factory=dict)         # configuration -> {vsum column: ours}
    vecto_energy_kwh: dict = field(default_factory=dict)   # vsum column -> VECTO's
    distance_km: dict = field(default_factory=dict)
    vecto_distance_km: float = 0.0
    steps: dict = field(default_factory=dict, repr=False)  # configuration -> per-step DataFrame
    vmod: object = field(default=None, repr=False)

    def error_percent(self, config: str) -> float:
        return 100.0 * (self.co2_g_per_km[config] - self.vecto_co2_g_per_km) / self.vecto_co2_g_per_km


@dataclass
class Comparison:
    job: str
    vecto_version: str
    runs: list

    def mean_absolute_error_percent(self, config: str) -> float:
        return float(np.mean([abs(r.error_percent(config)) for r in self.runs]))

    def max_absolute_error_percent(self, config: str) -> float:
        return float(np.max([abs(r.error_percent(config)) for r in self.runs]))

    def r_squared(self, config: str) -> float:
        vecto = np.array([r.vecto_co2_g_per_km for r in self.runs])
        ours = np.array([r.co2_g_per_km[config] for r in self.runs])
        total = np.sum((vecto - vecto.mean()) ** 2)
        return float(1 - np.sum((vecto - ours) ** 2) / total) if total > 0 else float("nan")

    def table(self) -> str:
        """The Table-6-style comparison and, per run, the energy terms side by side."""
        configs = list(CONFIGURATIONS)
        lines = [f"HES vs VECTO {self.vecto_version}: {self.job}", "",
                 "| vehicle | cycle | loading | mass [kg] | VECTO CO2 [g/km] | " + " | ".join(f"{c} [g/km] | err [%]" for c in configs) + " |",
                 "|---|---|---|---|---|" + "---|---|" * len(configs)]
        for r in self.runs:
            cells = " | ".join(f"{r.co2_g_per_km[c]:.2f} | {r.error_percent(c):+.2f}" for c in configs)
            lines.append(f"| {r.vehicle} | {r.mission} | {r.loading} | {r.mass_kg:.0f} | {r.vecto_co2_g_per_km:.2f} | {cells} |")
        lines.append("")
        for c in configs:
            lines.append(f"{c}: mean absolute error {self.mean_absolute_error_percent(c):.3f} %, "
                         f"max {self.max_absolute_error_percent(c):.3f} %, R^2 {self.r_squared(c):.5f}")
        for r in self.runs:
            lines += ["", f"energy [kWh], {r.mission} {r.loading} (distance VECTO {r.vecto_distance_km:.3f} km)",
                      "| term | VECTO | " + " | ".join(f"{c} | diff [%]" for c in configs) + " |",
                      "|---|---|" + "---|---|" * len(configs)]
            for term, vecto in r.vecto_energy_kwh.items():
                cells = []
                for c in configs:
                    ours = r.energy_kwh[c][term]
                    diff = 100 * (ours - vecto) / abs(vecto) if abs(vecto) > 1e-9 else float("nan")
                    cells.append(f"{ours:.3f} | {diff:+.2f}")
                lines.append(f"| {term.replace(' [kWh]', '')} | {vecto:.3f} | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        return {
            "job": self.job, "vecto_version": self.vecto_version,
            "configurations": {c: {"model": m, "options": o} for c, (m, o) in CONFIGURATIONS.items()},
            "summary": {c: {"mean_absolute_error_percent": self.mean_absolute_error_percent(c),
                            "max_absolute_error_percent": self.max_absolute_error_percent(c),
                            "r_squared": self.r_squared(c)} for c in CONFIGURATIONS},
            "runs": [{"vehicle": r.vehicle, "mission": r.mission, "loading": r.loading, "mass_kg": r.mass_kg,
                      "vecto_co2_g_per_km": r.vecto_co2_g_per_km, "co2_g_per_km": r.co2_g_per_km,
                      "error_percent": {c: r.error_percent(c) for c in r.co2_g_per_km},
                      "vecto_energy_kwh": r.vecto_energy_kwh, "energy_kwh": r.energy_kwh,
                      "distance_km": r.distance_km, "vecto_distance_km": r.vecto_distance_km} for r in self.runs],
        }


def _find_vmod(results_dir: Path, job_stem: str, mission: str, loading: str) -> Path:
    want_mission, want_loading = _key(mission), LOADING_KEYS[loading]
    for path in sorted(results_dir.glob("*.vmod")):
        name = _key(path.stem[len(job_stem):] if path.stem.startswith(job_stem) else path.stem)
        if name.startswith(want_mission) and want_loading in name[len(want_mission):]:
            return path
    _core.raise_input_error(str(results_dir), f"no .vmod for {mission} {loading} loading")


def _vecto_energy(row: dict, version_22: bool) -> dict:
    out = {}
    for column in ENERGY_TERMS:
        value = row.get(column)
        if value is None:
            continue
        if version_22 and column not in ("EposICE [kWh]", "EnegICE [kWh]"):
            if column == "Eacc [kWh]":
                continue  # 2.2's Eacc is the vehicle's acceleration work, not rotating inertia
            value = -value  # 2.2: energy put into the vehicle is positive, losses negative
        out[column] = float(value)
    return out


def compare(job_path, results_dir, declaration_dir=None, configurations=None) -> Comparison:
    job_path, results_dir = Path(job_path), Path(results_dir)
    runs = {(r.mission, r.loading): r for r in load_job(job_path, declaration_dir)}
    summaries = sorted(results_dir.glob("*.vsum"))
    if not summaries:
        _core.raise_input_error(str(results_dir), "no .vsum file")
    rows = files.read_vsum(summaries[0])
    version_22 = any((row.get("Eair [kWh]") or 0) < 0 for row in rows)
    configs = configurations or list(CONFIGURATIONS)
    # What differs between the VECTO versions that wrote the results: the CO2 basis (notes 4.9),
    # and 2.2's 1 Hz steps evaluate the driveline at the step's mean speed, 3.0.1 at its end
    # speed (notes 7.3; for 2.2 inferred from its results, which the mean-speed scheme matches).
    version_options = {"co2": "vecto_2.2", "step": "mean_speed"} if version_22 else {"co2": "vecto_3.0.1"}
    compared = []
    for row in rows:
        if str(row.get("Status", "Success")) != "Success":
            continue
        mission_key = _key(str(row["Cycle [-]"]).rsplit(".", 1)[0])
        candidates = [r for (m, _), r in runs.items() if _key(m) == mission_key]
        if not candidates:
            _core.raise_input_error(f"{summaries[0].name}: Cycle", f"mission {row['Cycle [-]']!r} is not in the job's segment")
        loading_kg = float(row["Loading [kg]"])
        run = min(candidates, key=lambda r: abs(r.payload_kg - loading_kg))
        if abs(run.payload_kg - loading_kg) > 1.0:
            # VECTO 2.2 caps the reference load at the full payload: simulate VECTO's mass.
            run.vehicle["vehicle"]["max_payload_kg"] = max(run.vehicle["vehicle"]["max_payload_kg"], loading_kg)
            run.vehicle["vehicle"]["payload_fraction"] = loading_kg / run.vehicle["vehicle"]["max_payload_kg"]
        vmod_path = _find_vmod(results_dir, job_path.stem, run.mission, run.loading)
        frame = files.read_vmod(vmod_path)
        cycle = cycle_from_vmod(frame)
        category = run.vehicle["vehicle"]["category"].replace("_", " ")
        result = RunComparison(f"class {run.hdv_class} {category}", run.mission, run.loading,
                               float(row["Mass [kg]"]) + loading_kg, float(row["CO2 [g/km]"]),
                               vecto_energy_kwh=_vecto_energy(row, version_22),
                               vecto_distance_km=float(row["distance [km]"]), vmod=frame)
        step_s = _column(frame, "dt", vmod_path, required=False)
        step_s = np.ones(len(frame)) if step_s is None else step_s
        for column, term in MODAL_TERMS.items():
            if column in frame.columns:
                result.vecto_energy_kwh[f"{column.split(' [')[0]} (vmod) [kWh]"] = float(np.nansum(frame[column] * step_s) / 3600)
        for c in configs:
            model, options = CONFIGURATIONS[c]
            if model == "vecto":
                options = {**options, **version_options}
            sim = simulate(run.vehicle, cycle, whtc_weights_outside_phases=run.whtc_weights, model=model, model_options=options)
            energy = sim.summary["energy_kwh"]
            # Grams over VECTO's distance: VECTO's .vsum distance follows the cycle's positions,
            # which run 0.01-0.05 % ahead of the distance its own speed trace drives (its log's
            # "distance diverges"); the same km isolates the model from that bookkeeping.
            result.co2_g_per_km[c] = sim.summary["co2_g"] / result.vecto_distance_km
            result.distance_km[c] = sim.summary["distance_km"]
            result.energy_kwh[c] = {col: sum(energy[t] for t in terms) for col, terms in ENERGY_TERMS.items()
                                    if col in result.vecto_energy_kwh}
            for column, term in MODAL_TERMS.items():
                key = f"{column.split(' [')[0]} (vmod) [kWh]"
                if key in result.vecto_energy_kwh:
                    result.energy_kwh[c][key] = energy[term]
            result.steps[c] = sim.steps
        compared.append(result)
    return Comparison(job_path.name, "2.2" if version_22 else "3.0.1", compared)


def plot(comparison: Comparison, out_dir) -> list[Path]:
    """Per run, like the paper's Fig. 13 and 14: engine power and cumulative fuel over time."""
    try:
        import matplotlib
    except ImportError:
        _core.raise_input_error("plots", "need matplotlib (pip install matplotlib), or pass --no-plots")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for r in comparison.runs:
        vmod = r.vmod
        t = _column(vmod, "time", "vmod")
        dt = _column(vmod, "dt", "vmod", required=False)
        dt = np.ones_like(t) if dt is None else dt
        fig, (ax_p, ax_f) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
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
        path = out / f"{r.mission}_{r.loading}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_report(comparison: Comparison, out_dir, plots: bool = True) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "comparison.md").write_text(comparison.table())
    (out / "comparison.json").write_text(json.dumps(comparison.to_dict(), indent=1) + "\n")
    written = [out / "comparison.md", out / "comparison.json"]
    if plots:
        written += plot(comparison, out)
    return written
