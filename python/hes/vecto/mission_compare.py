"""Our mission runs of a job (hes.vecto.run) against a VECTO results folder, run by run, from
VECTO's .vsum alone (no .vmod needed): CO2, fuel, distance, driving time and mean speed.

Each Success row of the .vsum is matched to our run of the same mission (its Cycle) and loading
(its Loading [kg]); a row VECTO aborted, or left without results, is listed as excluded with the
reason. VECTO 2.2 and 3.0.1 summaries differ in their CO2 basis (notes 1.13, 4.9): 3.0.1 writes
3.16 x FC-Map, 2.2 3.16 x FC-Final (WHTC-corrected); our CO2 is compared on the basis of the
version that wrote the summary, computed from the same run."""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..json_text import number_or_null
from . import files
from . import run as job_runs

DISTANCE_WARNING_PERCENT = 0.1
TIME_WARNING_PERCENT = 1.0
LOADING_MATCH_KG = 1.0
# Columns a .vsum must have for a run-by-run comparison (both 2.2 and 3.0.1 write them).
REQUIRED = ("Cycle [-]", "time [s]", "distance [km]", "speed [km/h]", "CO2 [g/km]", "Loading [kg]")
FUEL_COLUMNS = ("FC-Final [g/km]", "FC-Map [g/km]")


def _key(text) -> str:
    return re.sub(r"[^a-z0-9]", "", str(text).lower())


def _pct(ours, vecto):
    return 100.0 * (ours - vecto) / vecto if isinstance(vecto, float) and vecto != 0 and math.isfinite(ours) else math.nan


@dataclass
class MissionRunComparison:
    vecto_job: str            # the .vsum's Job [-] cell
    vecto_row: int            # its line in the .vsum
    run: str                  # our run name
    mission: str
    loading: str
    loading_kg: float
    vecto: dict               # metric -> VECTO's value
    ours: dict                # metric -> ours
    warnings: list = field(default_factory=list)

    def difference_percent(self, metric: str) -> float:
        return _pct(self.ours.get(metric, math.nan), self.vecto.get(metric))


METRICS = (("co2_g_per_km", "CO2 [g/km]"), ("fc_final_g_per_km", "FC-Final [g/km]"), ("fc_map_g_per_km", "FC-Map [g/km]"),
           ("distance_km", "distance [km]"), ("time_s", "time [s]"), ("speed_kmh", "speed [km/h]"))


@dataclass
class MissionComparison:
    job: str
    vsum: str
    vecto_version: str
    runs: list
    excluded: list            # {"vecto_job", "row", "cycle", "loading_kg", "reason"}
    not_in_vecto: list        # our runs no VECTO row matched
    job_run: object = field(default=None, repr=False)

    def mean_absolute_error_percent(self, metric: str = "co2_g_per_km") -> float:
        values = [abs(r.difference_percent(metric)) for r in self.runs if math.isfinite(r.difference_percent(metric))]
        return float(np.mean(values)) if values else math.nan

    def max_absolute_error_percent(self, metric: str = "co2_g_per_km") -> float:
        values = [abs(r.difference_percent(metric)) for r in self.runs if math.isfinite(r.difference_percent(metric))]
        return float(np.max(values)) if values else math.nan

    def warnings(self) -> list:
        return [w for r in self.runs for w in r.warnings]

    def frame(self) -> pd.DataFrame:
        rows = []
        for r in self.runs:
            row = {"vecto_job": r.vecto_job, "vsum_row": r.vecto_row, "run": r.run, "mission": r.mission,
                   "loading": r.loading, "loading_kg": r.loading_kg}
            for metric, _ in METRICS:
                row[f"vecto_{metric}"] = r.vecto.get(metric, math.nan)
                row[metric] = r.ours.get(metric, math.nan)
                row[f"{metric}_diff_percent"] = r.difference_percent(metric)
            row["warnings"] = "; ".join(r.warnings)
            rows.append(row)
        return pd.DataFrame(rows)

    def table(self) -> str:
        basis = "3.16 x FC-Map" if self.vecto_version == "3.0.1" else "3.16 x FC-Final (WHTC-corrected)"
        lines = [f"HES missions vs VECTO {self.vecto_version}: {self.job} ({self.vsum}; CO2 basis {basis}, ours the same)", "",
                 "| .vsum row | run | loading [kg] | VECTO CO2 [g/km] | HES [g/km] | err [%] | VECTO FC-Map [g/km] | HES | err [%] | "
                 "VECTO [km] | HES [km] | diff [%] | VECTO [s] | HES [s] | diff [%] | VECTO [km/h] | HES [km/h] | diff [%] |",
                 "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

        def cells(r, metric, digits):
            vecto = r.vecto.get(metric, math.nan)
            if not math.isfinite(vecto):  # the .vsum lacks the column or the cell
                return f"n/a | {r.ours.get(metric, math.nan):.{digits}f} | n/a"
            return f"{vecto:.{digits}f} | {r.ours.get(metric, math.nan):.{digits}f} | {r.difference_percent(metric):+.{max(2, digits)}f}"

        for r in self.runs:
            lines.append(f"| {r.vecto_row} | {r.run} | {r.loading_kg:.2f} | {cells(r, 'co2_g_per_km', 2)} | {cells(r, 'fc_map_g_per_km', 2)} | "
                         f"{cells(r, 'distance_km', 3)} | {cells(r, 'time_s', 1)} | {cells(r, 'speed_kmh', 2)} |")
        lines.append("")
        if self.runs:
            lines.append(f"CO2: mean absolute error {self.mean_absolute_error_percent():.3f} % over {len(self.runs)} runs, "
                         f"max {self.max_absolute_error_percent():.3f} %")
            for metric, label in (("fc_map_g_per_km", "FC-Map"), ("fc_final_g_per_km", "FC-Final"), ("distance_km", "distance"),
                                  ("time_s", "driving time")):
                if not math.isfinite(self.mean_absolute_error_percent(metric)):
                    column = dict(METRICS)[metric]
                    lines.append(f"{label}: n/a (no value in the .vsum's column {column!r})")
                    continue
                lines.append(f"{label}: mean absolute difference {self.mean_absolute_error_percent(metric):.3f} %, "
                             f"max {self.max_absolute_error_percent(metric):.3f} %")
            declaration = self.job_run is None or self.job_run.plan.mode == "declaration"
            if self.vecto_version == "3.0.1" and declaration:  # an engineering job has no mission weights
                lines.append("(3.0.1's FC-Final carries the WHTC factor of the segment's last mission with urban and rural "
                             "swapped, for every run (notes 4.9); ours the run's own mission weights.)")
        for w in self.warnings():
            lines.append(f"WARNING: {w}")
        for e in self.excluded:
            lines.append(f"EXCLUDED: VECTO run {e['vecto_job']} (row {e['row']}, {e['cycle']}, {e['loading_kg']} kg loading): {e['reason']}")
        for name in self.not_in_vecto:
            lines.append(f"NOT IN VECTO'S RESULTS: our run {name} (no .vsum row of its mission and loading)")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        return {"job": self.job, "vsum": self.vsum, "vecto_version": self.vecto_version,
                "co2_basis": "3.16 x FC-Map" if self.vecto_version == "3.0.1" else "3.16 x FC-Final",
                # null, not NaN (no JSON number), where no run has the metric (an empty or 0 .vsum cell)
                "summary": {m: {"mean_absolute_error_percent": number_or_null(self.mean_absolute_error_percent(m)),
                                "max_absolute_error_percent": number_or_null(self.max_absolute_error_percent(m))}
                            for m, _ in METRICS},
                "warnings": self.warnings(), "excluded": self.excluded, "not_in_vecto": self.not_in_vecto,
                "runs": json.loads(self.frame().to_json(orient="records"))}


def _check_row(row: dict, where: str):
    """None for a row with results, else why it has none. A cell of text where VECTO writes a
    number is bad input (InputError naming row and column)."""
    for column in REQUIRED[1:] + FUEL_COLUMNS:
        value = row.get(column)
        if isinstance(value, str) and value != "-":
            files.fail(f"{where}, column {column}", f"not a number: {files.show(value)}")
    status = row.get("Status")
    if status is not None and str(status) != "Success":
        return f"VECTO status {files.show(status, 80)}"
    for column in REQUIRED[1:]:
        if not isinstance(row.get(column), float):
            return f"no {column} result (an empty cell)"
    if not row["distance [km]"] > 0 or not row["CO2 [g/km]"] > 0:
        return f"no result (distance {row['distance [km]']:g} km, CO2 {row['CO2 [g/km]']:g} g/km)"
    return None


def compare_missions(job_path, results_dir, declaration_dir=None, *, shift_strategy=None, allow_outside_refs=False,
                     workers=None, record_steps=False) -> MissionComparison:
    """Simulates the job's missions that VECTO's .vsum has results for and compares run by run."""
    job_path, results_dir = Path(job_path), Path(results_dir)
    vsum = files.find_vsum(results_dir, job_path)
    header, raw = files.read_csv_cells(vsum, comments=False)
    for column in REQUIRED:
        if column not in header:
            files.fail(files.file_name(vsum), f"no column {column!r} (a VECTO .vsum has it)")
    rows = files.read_vsum(vsum)
    version = files.vsum_version(header, rows)
    plan = job_runs.plan_job(job_path, declaration_dir, allow_outside_refs=allow_outside_refs)
    by_mission = {}
    for r in plan.runs:
        by_mission.setdefault(_key(r.mission), []).append(r)

    matches, excluded, extra = [], [], {}
    for (line, _), row in zip(raw, rows):
        cycle = str(row.get("Cycle [-]"))
        label = {"vecto_job": str(row.get("Job [-]", f"row {line}")), "row": line, "cycle": cycle,
                 "loading_kg": row.get("Loading [kg]")}
        other_job = row.get("Input File [-]")
        problem = (f"a run of another job ({files.show(other_job, 80)})" if isinstance(other_job, str) and
                   _key(Path(other_job.replace("\\", "/")).name) != _key(job_path.name) else None)
        problem = problem or _check_row(row, f"{files.file_name(vsum)}: row {line}")
        if problem:
            excluded.append({**label, "reason": problem})
            continue
        mission_key = _key(cycle.rsplit(".", 1)[0] if cycle.lower().endswith(".vdri") else cycle)
        candidates = by_mission.get(mission_key)
        if not candidates:
            files.fail(f"{files.file_name(vsum)}: row {line}, column Cycle",
                       f"{files.show(cycle)} is not a {'mission' if plan.mode == 'declaration' else 'cycle'} of the job "
                       f"(has {', '.join(dict.fromkeys(r.mission for r in plan.runs))})")
        loading_kg = row["Loading [kg]"]
        ours = min(candidates, key=lambda r: abs(r.loading_kg - loading_kg))
        if abs(ours.loading_kg - loading_kg) > LOADING_MATCH_KG:
            # No run of ours at VECTO's loading (e.g. 2.2 caps a reference load at the full payload):
            # one more run of that mission at VECTO's loading.
            key = (ours.mission, round(loading_kg, 3))
            if key not in extra:
                vehicle = json.loads(json.dumps(ours.vehicle))
                v = vehicle["vehicle"]
                v["max_payload_kg"] = max(v["max_payload_kg"], loading_kg)
                v["payload_fraction"] = loading_kg / v["max_payload_kg"] if v["max_payload_kg"] > 0 else 0.0
                extra[key] = replace(ours, name=f"{ours.name}_at_{loading_kg:.0f}kg", loading="vecto", loading_kg=loading_kg,
                                     vehicle=vehicle, notes=ours.notes + [f"run at VECTO's loading {loading_kg:.2f} kg, "
                                                                          f"which none of the job's loadings is"])
            ours = extra[key]
        matches.append((line, row, ours))
    if not matches:
        first = (f"{len(excluded)} excluded, the first {excluded[0]['cycle']} {excluded[0]['loading_kg']} kg: "
                 f"{excluded[0]['reason']}") if excluded else "the .vsum has no rows"
        files.fail(str(results_dir), f"no VECTO run to compare with ({first})")
    used = list(dict.fromkeys(id(r) for _, _, r in matches))
    wanted = [r for r in list(plan.runs) + list(extra.values()) if id(r) in used]
    run_plan = replace(plan, runs=wanted)
    job_run = job_runs.execute(run_plan, shift_strategy=shift_strategy, record_steps=record_steps, workers=workers)
    ours_rows = {r["run"]: r for r in job_run.summary.to_dict("records")}

    compared = []
    for line, row, run in matches:
        mine = ours_rows[run.name]
        if mine["status"] != "Success":
            excluded.append({"vecto_job": str(row.get("Job [-]")), "row": line, "cycle": str(row["Cycle [-]"]),
                             "loading_kg": row["Loading [kg]"], "reason": f"our run {run.name} aborted: {mine['error']}"})
            continue
        result = job_run.results[run.name]
        km = result.summary["distance_km"]
        co2 = mine["co2_g_per_km"] if version == "3.0.1" else job_runs.CO2_PER_FUEL * result.summary["fuel_g"] / km
        ours = {"co2_g_per_km": co2, "fc_final_g_per_km": mine["fc_final_g_per_km"], "fc_map_g_per_km": mine["fc_map_g_per_km"],
                "distance_km": km, "time_s": mine["time_s"], "speed_kmh": mine["speed_kmh"]}
        vecto = {metric: row.get(column) for metric, column in METRICS}
        vecto = {k: (v if isinstance(v, float) else math.nan) for k, v in vecto.items()}
        c = MissionRunComparison(str(row.get("Job [-]")), line, run.name, run.mission, run.loading, run.loading_kg, vecto, ours)
        c.warnings += [f"{run.name}: {n}" for n in run.notes]
        d = c.difference_percent("distance_km")
        if abs(d) > DISTANCE_WARNING_PERCENT:
            c.warnings.append(f"{run.name}: distance {km:.3f} km differs from VECTO's {vecto['distance_km']:.3f} km by "
                              f"{d:+.2f} % (over {DISTANCE_WARNING_PERCENT} %)")
        t = c.difference_percent("time_s")
        if abs(t) > TIME_WARNING_PERCENT:
            c.warnings.append(f"{run.name}: driving time {mine['time_s']:.1f} s differs from VECTO's {vecto['time_s']:.1f} s "
                              f"by {t:+.2f} % (over {TIME_WARNING_PERCENT} %)")
        compared.append(c)
    matched = {r.name for _, _, r in matches}
    not_in_vecto = [r.name for r in plan.runs if r.name not in matched]
    return MissionComparison(job_path.name, vsum.name, version, compared, excluded, not_in_vecto, job_run)


def write_report(comparison: MissionComparison, out_dir) -> list:
    """The comparison and (with steps) the job run's outputs, all or nothing (docs/robustness.md
    rule 3): every file to a temporary first, then renamed, the job run's step tables and summary
    first and the comparison that describes them last. A failed write leaves the folder as it was."""
    from ..outputs import text_writer, write_all

    out = files.check_out_dir(out_dir)
    paths = [out / n for n in ("missions_comparison.csv", "missions_comparison.json", "missions_comparison.md")]
    items, stale, written = [], [], []
    if comparison.job_run is not None:
        for p in paths:
            files.check_not_input(p, comparison.job_run.plan.inputs)
        job_runs._check_outputs(comparison.job_run.plan, out, bool(comparison.job_run.steps))
        items, stale, written = job_runs.output_items(comparison.job_run, out)
    items = items + [(paths[0], lambda p: comparison.frame().to_csv(p, index=False, float_format="%.10g")),
                     (paths[1], text_writer(json.dumps(comparison.to_dict(), indent=1) + "\n")),
                     (paths[2], text_writer(comparison.table()))]
    write_all(items, stale=stale)
    return [paths[2], paths[0], paths[1]] + written
