"""A VECTO job run as VECTO runs it: every mission and loading of a declaration job (the
segment's missions, empty/reference/full as VECTO 3.0.1 defines them, from the job and the
declaration tables alone), or the listed cycles of an engineering-mode job with the job's own
loading and files; one summary row per run like VECTO's .vsum, and a per-step table per run.

Distance-based cycles (.vdri with an `s` column, every declaration mission) are driven by
VECTO's driver (`driver="vecto"`, `hes.vecto.mission_cycle`); time-based .vdri cycles follow
their speed trace. Every run uses the VECTO-parity model (`model="vecto"`)."""
from __future__ import annotations

import concurrent.futures
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _core
from . import declaration as decl
from . import files, importer

# Our summary column -> the VECTO .vsum column it corresponds to (same definition, our unit in the name).
VSUM_COLUMNS = {
    "job": "Job [-]", "cycle": "Cycle [-]", "status": "Status",
    "time_s": "time [s]", "distance_km": "distance [km]", "speed_kmh": "speed [km/h]",
    "fc_map_g_per_h": "FC-Map [g/h]", "fc_map_g_per_km": "FC-Map [g/km]",
    "fc_whtcc_g_per_km": "FC-WHTCc [g/km]", "fc_final_g_per_km": "FC-Final [g/km]",
    "fc_final_l_per_100km": "FC-Final [l/100km]", "fc_final_l_per_100tkm": "FC-Final [l/100tkm]",
    "co2_g_per_km": "CO2 [g/km]", "co2_g_per_tkm": "CO2 [g/tkm]",
    "epos_ice_kwh": "EposICE [kWh]", "eneg_ice_kwh": "EnegICE [kWh]", "eair_kwh": "Eair [kWh]",
    "eroll_kwh": "Eroll [kWh]", "egrad_kwh": "Egrad [kWh]", "eacc_kwh": "Eacc [kWh]", "eaux_kwh": "Eaux [kWh]",
    "ebrake_kwh": "Ebrake [kWh]", "etransm_kwh": "Etransm [kWh]", "eretarder_kwh": "Eretarder [kWh]",
    "mass_kg": "Mass [kg]", "loading_kg": "Loading [kg]",
}
# Our energy terms summed for each E_* column, with 3.0.1's signs (losses positive, notes 1.13).
ENERGY_COLUMNS = {
    "epos_ice_kwh": ("engine_positive",), "eneg_ice_kwh": ("engine_negative",), "eair_kwh": ("air_drag",),
    "eroll_kwh": ("rolling_resistance",), "egrad_kwh": ("grade",), "eacc_kwh": ("engine_inertia", "gearbox_inertia"),
    "eaux_kwh": ("auxiliaries",), "ebrake_kwh": ("brake",), "etransm_kwh": ("gearbox_loss", "axle_loss"),
    "eretarder_kwh": ("retarder_loss",),
}
SUMMARY_COLUMNS = (
    "job", "run", "mission", "cycle", "loading", "status", "error", "loading_kg", "mass_kg", "total_mass_kg",
    "time_s", "distance_km", "speed_kmh", "fc_map_g_per_h", "fc_map_g_per_km", "fc_whtcc_g_per_km",
    "fc_final_g_per_km", "fc_final_l_per_100km", "fc_final_l_per_100tkm", "co2_g_per_km", "co2_g_per_tkm",
    *ENERGY_COLUMNS, "reduced_speed_time_s", "gear_shifts", "warnings",
)
FUEL_DENSITY_KG_PER_L = 0.832  # VECTO's diesel density for FC-Final [l/100km] (notes 1.13, 2.2)
CO2_PER_FUEL = 3.16           # VECTO's kg CO2 per kg fuel (notes 2.2)
SHIFT_STRATEGIES = ("hes", "vecto")
DEFAULT_SHIFT_STRATEGY = "vecto"  # VECTO's polygons and traction interruption, as VECTO runs its missions
LOADINGS = importer.LOADINGS


def _key(text) -> str:
    """Mission and loading names compared without case, spaces, '_' and '-' ("Long_Haul" = "LongHaul")."""
    return "".join(c for c in str(text).casefold() if c.isalnum())


@dataclass
class PlannedRun:
    """One simulation of a job: the native vehicle, its cycle and how to drive it."""
    name: str                 # file-safe, e.g. "LongHaul_reference"
    mission: str              # declaration mission, or the cycle's stem in engineering mode
    loading: str              # empty / reference / full, or "job" (engineering mode's own loading)
    loading_kg: float
    mass_kg: float            # curb + body/trailer mass, without the loading (VECTO's Mass [kg])
    vehicle: dict
    cycle_path: Path
    whtc_weights: tuple
    distance_based: bool
    acceleration_limits: object = None  # a .vacc path or None (the declaration Truck.vacc)
    notes: list = field(default_factory=list)
    model_options: dict = field(default_factory=dict)  # over the vecto preset (engineering: the .vgbx's Inertia)

    @property
    def cycle_name(self) -> str:
        return self.cycle_path.name


@dataclass
class JobPlan:
    job_path: Path
    mode: str                 # "declaration" or "engineering"
    runs: list
    inputs: dict              # file -> sha256 of every input read
    hdv_class: object = None
    declaration_dir: object = None
    vecto_strategy_limits: list = field(default_factory=list)  # (field, reason) VECTO's strategy here cannot follow


@dataclass
class JobRun:
    """The runs of a job: `summary` (one row per run, .vsum-like), `steps` (run name -> per-step
    DataFrame, when recorded), `results` (run name -> hes.Result), `document` (run.json)."""
    plan: JobPlan
    summary: pd.DataFrame
    steps: dict
    results: dict
    document: dict
    warnings: dict = field(default_factory=dict)  # run name -> its warnings (also in the summary's warnings column)

    def write(self, out_dir) -> list:
        return write_outputs(self, out_dir)


# ------------------------------------------------------------------------------------ planning

def _digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _declaration_inputs(folder: Path, cycles) -> dict:
    """Digests of the declaration tables a declaration run depends on."""
    names = ["SegmentTable.csv", "Wheels.csv", "Rims.csv", "WHTC-Weighting-Factors.csv", "PT1.csv", "VACC/Truck.vacc",
             *(f"VAUX/{n}" for n in ("Fan-Tech.csv", "SP-Table.csv", "SP-Tech.csv", "HVAC-Table.csv", "PS-Table.csv",
                                     "ES-Tech.csv", "ALT-Tech.csv"))]
    out = {str(folder / n): _digest(folder / n) for n in names if (folder / n).is_file()}
    out.update({str(c): _digest(c) for c in cycles})
    return out


def _select(runs: list, missions, loadings, available_missions: list, where: str) -> list:
    """The runs of the named missions and loadings; an unknown name is one InputError."""
    if missions:
        known = {_key(m): m for m in available_missions}
        for name in missions:
            if _key(name) not in known:
                files.fail("--missions", f"{files.show(name)} is not a {where} (has {', '.join(available_missions)})")
        wanted = {_key(m) for m in missions}
        runs = [r for r in runs if _key(r.mission) in wanted]
    if loadings:
        present = list(dict.fromkeys(r.loading for r in runs))
        for name in loadings:
            if _key(name) not in {_key(p) for p in present}:
                files.fail("--loadings", f"{files.show(name)} is not a loading of this job (has {', '.join(present)})")
        wanted = {_key(l) for l in loadings}
        runs = [r for r in runs if _key(r.loading) in wanted]
    return runs


def plan_job(job_path, declaration_dir=None, *, missions=None, loadings=None, allow_outside_refs=False) -> JobPlan:
    """Every run the job implies, checked and built before anything is simulated."""
    job_path = Path(job_path)
    doc = files.read_json(job_path)
    job_body = files.body(doc, job_path)
    declared = job_body.get("SavedInDeclMode", True)
    if not isinstance(declared, bool):
        files.fail(f"{files.file_name(job_path)}: Body.SavedInDeclMode", "must be true or false")
    if job_body.get("EngineOnlyMode") is True:
        files.fail(f"{files.file_name(job_path)}: Body.EngineOnlyMode", "engine-only jobs are not simulated by HES")
    _check_driver_settings(job_body, job_path, declared)
    if declared:
        return _plan_declaration(job_path, declaration_dir, missions, loadings, allow_outside_refs)
    return _plan_engineering(job_path, declaration_dir, missions, loadings, allow_outside_refs)


# HES's VECTO driver (cpp/src/control/vecto_driver.hpp) has VECTO's declaration driver settings
# built in (notes 1.2, 6.2, 6.3): look-ahead coasting on, at -0.5 m/s2 from 50 km/h; overspeed
# +5 km/h downhill above a 50 km/h target. (field, key, value) as a job would write them.
_DECLARATION_DRIVER = (("LAC", "Enabled", True), ("LAC", "Dec", -0.5), ("LAC", "MinSpeed", 50.0),
                       ("OverSpeedEcoRoll", "MinSpeed", 50.0), ("OverSpeedEcoRoll", "OverSpeed", 5.0))


def _check_driver_settings(job_body: dict, job_path: Path, declared: bool) -> None:
    """The job's driver settings where they would change what VECTO simulates and HES cannot
    follow: refused with the field, never run with other settings than VECTO's. 3.0.1 reads
    only OverSpeedEcoRoll.Mode in declaration mode (the rest is fixed); in engineering mode it
    reads LAC and OverSpeedEcoRoll too."""
    name = files.file_name(job_path)
    for key in ("LAC", "OverSpeedEcoRoll"):
        if key in job_body and not isinstance(job_body[key], dict):
            files.fail(f"{name}: Body.{key}", "must be an object")
    mode = (job_body.get("OverSpeedEcoRoll") or {}).get("Mode", "OverSpeed")
    if not isinstance(mode, str) or mode.casefold() != "overspeed":
        # 3.0.1 accepts EcoRoll but has no eco-roll: such a run has no overspeed (notes 6.2).
        files.fail(f"{name}: Body.OverSpeedEcoRoll.Mode",
                   f"{files.show(mode)} is not simulated by HES: its VECTO driver always allows overspeed (+5 km/h "
                   f"downhill), as VECTO runs Mode 'OverSpeed'; with 'EcoRoll' VECTO 3.0.1 has no overspeed")
    if declared:
        return
    for group, key, fixed in _DECLARATION_DRIVER:
        obj = job_body.get(group)
        if not isinstance(obj, dict) or key not in obj:
            continue
        value = obj[key]
        same = value is fixed if isinstance(fixed, bool) else (files._is_number(value) and abs(float(value) - fixed) < 1e-9)
        if not same:
            files.fail(f"{name}: Body.{group}.{key}",
                       f"{files.show(json.dumps(value), 40)} is not simulated by HES: its VECTO driver uses VECTO's "
                       f"declaration value {json.dumps(fixed)} (look-ahead coasting from 50 km/h at -0.5 m/s2, "
                       f"overspeed +5 km/h above 50 km/h)")


def _plan_declaration(job_path, declaration_dir, missions, loadings, allow_outside_refs) -> JobPlan:
    if not (declaration_dir or os.environ.get("HES_VECTO_DECLARATION")):
        files.fail("--declaration", f"{files.file_name(job_path)} is a declaration job: its missions come from VECTO's "
                                    f"declaration folder (segment table, mission cycles, aux tables); pass --declaration "
                                    f"DIR or set HES_VECTO_DECLARATION")
    imported = importer.load_job(job_path, declaration_dir, allow_outside_refs=allow_outside_refs)
    declaration_dir = Path(declaration_dir or os.environ.get("HES_VECTO_DECLARATION"))
    runs = []
    for r in imported:
        v = r.vehicle["vehicle"]
        notes = []
        full_kg = next((o.payload_kg for o in imported if o.mission == r.mission and o.loading == "full"), None)
        if r.loading == "reference" and full_kg is not None and r.payload_kg > full_kg + 1e-9:
            notes.append(f"reference loading {r.payload_kg:.2f} kg exceeds the full payload {full_kg:.2f} kg: VECTO 3.0.1 "
                         f"keeps it (its run aborts there), VECTO 2.2 caps it at the full payload")
        runs.append(PlannedRun(name=r.name, mission=r.mission, loading=r.loading, loading_kg=r.payload_kg,
                               mass_kg=v["curb_mass_kg"], vehicle=r.vehicle, cycle_path=Path(r.cycle_path),
                               whtc_weights=tuple(r.whtc_weights), distance_based=True, notes=notes))
    available = list(dict.fromkeys(r.mission for r in runs))
    hdv_class = imported[0].hdv_class if imported else None
    runs = _select(runs, missions, loadings, available, f"mission of HDV class {hdv_class}")
    inputs = dict(imported[0].sources) if imported else {}
    inputs.update(_declaration_inputs(declaration_dir, sorted({r.cycle_path for r in runs})))
    return JobPlan(job_path, "declaration", runs, inputs, hdv_class, declaration_dir)


# ------------------------------------------------------------------------- engineering mode

CROSSWIND = {"CdOfVdecl": "vecto_declaration", "NoCorrection": "none", "Off": "none"}


def _number(obj, key, path, where, minimum=None, default=None):
    value = files.json_value(obj, key, path, where, default=default)
    if minimum is not None and not value >= minimum:
        files.fail(f"{files.file_name(path)}: {where}.{key}", f"must be >= {minimum:g}, got {value:g}")
    return value


def _engineering_vehicle(job, job_path) -> tuple:
    """The native vehicle of an engineering-mode job: the .vveh's own loading, body mass, rdyn,
    axle shares and wheel inertias, the .veng's inertia (notes 1.3, 3.5)."""
    veh, eng, gbx = job.vehicle, job.engine, job.gearbox
    vpath, epath, gpath = job.files["vehicle"], job.files["engine"], job.files["gearbox"]
    category = importer.vehicle_category(veh, vpath)
    curb = _number(veh, "CurbWeight", vpath, "Body", minimum=0)
    extra = _number(veh, "CurbWeightExtra", vpath, "Body", minimum=0, default=0.0)
    loading = _number(veh, "Loading", vpath, "Body", minimum=0, default=0.0)
    rdyn_mm = _number(veh, "rdyn", vpath, "Body")
    if not rdyn_mm > 0:
        files.fail(f"{files.file_name(vpath)}: Body.rdyn", f"must be > 0 mm, got {rdyn_mm:g}")
    mode = veh.get("CdCorrMode", "CdOfVdecl")
    if mode not in CROSSWIND:
        files.fail(f"{files.file_name(vpath)}: Body.CdCorrMode",
                   f"{files.show(mode)} is not simulated by HES (CdOfVdecl, NoCorrection or Off; CdOfVeng/CdOfBeta need "
                   f"a .vcdv/.vcdb curve)")
    axles = veh["AxleConfig"]["Axles"]
    axle_list, wheels_inertia = [], 0.0
    for i, a in enumerate(axles):
        where = f"Body.AxleConfig.Axles[{i}]"
        share = _number(a, "AxleWeightShare", vpath, where, minimum=0)
        inertia = _number(a, "Inertia", vpath, where, minimum=0)
        tyres = 4 if a["TwinTyres"] else 2
        wheels_inertia += tyres * inertia
        axle_list.append({"rrc_iso": float(a["RRCISO"]), "fz_iso_n": float(a["FzISO"]), "tyres": tyres, "load_share": share})
    total_share = sum(a["load_share"] for a in axle_list)
    if not total_share > 0:
        files.fail(f"{files.file_name(vpath)}: Body.AxleConfig.Axles[].AxleWeightShare", "must add up to more than 0")
    for a in axle_list:
        a["load_share"] /= total_share
    notes = []
    if abs(total_share - 1) > 1e-3:
        notes.append(f"axle weight shares add up to {total_share:g}; scaled to 1")
    inertia = _number(eng, "Inertia", epath, "Body", minimum=0, default=0.0)
    if not inertia > 0:
        files.fail(f"{files.file_name(epath)}: Body.Inertia", "an engineering-mode engine needs its inertia (> 0 kg m2)")
    # .vgbx keys as VECTO writes them (notes 1.7): TqReserve and StartTqReserve in %.
    torque_reserve = _number(gbx, "TqReserve", gpath, "Body", minimum=0, default=20.0) / 100
    start_reserve = _number(gbx, "StartTqReserve", gpath, "Body", minimum=0, default=20.0) / 100
    for key, limit in (("TqReserve", torque_reserve), ("StartTqReserve", start_reserve)):
        if limit > 0.9:
            files.fail(f"{files.file_name(gpath)}: Body.{key}", f"must be <= 90 %, got {100 * limit:g}")
    skip_gears = files.json_value(gbx, "SkipGears", gpath, "Body", "bool", default=True)
    shift_time = _number(gbx, "ShiftTime", gpath, "Body", minimum=0, default=2.0)
    _engineering_gearbox_limits(gbx, gpath)
    vehicle = {
        "format": "hes-vehicle", "format_version": 1,
        "name": f"{Path(job_path).stem[:200]}",
        "description": f"Imported from VECTO engineering-mode job {Path(job_path).name} ({loading:.2f} kg loading)",
        "source": {"vecto_job": str(job_path), "mode": "engineering", "loading_kg": loading},
        "vehicle": {
            "category": importer.CATEGORIES[category], "curb_mass_kg": curb + extra,
            "max_payload_kg": loading, "payload_fraction": 1.0 if loading > 0 else 0.0,
            "cda_m2": _number(veh, "CdA", vpath, "Body"), "crosswind_correction": CROSSWIND[mode],
            "rolling_resistance_coefficient": sum(a["load_share"] * a["rrc_iso"] for a in axle_list),
            "tyre_dynamic_radius_m": rdyn_mm / 1000, "wheels_inertia_kgm2": wheels_inertia, "axles": axle_list,
        },
        "engine": {
            "fuel": "diesel", "displacement_cm3": float(eng["Displacement"]), "idle_speed_rpm": float(eng["IdlingSpeed"]),
            "inertia_kgm2": inertia,
            "full_load_curve": {k: [float(x) for x in job.full_load[k]] for k in ("speed_rpm", "full_load_torque_nm", "drag_torque_nm")},
            "fuel_map": importer._rows(job.fuel_map, "speed_rpm", "torque_nm", "fuel_g_per_h"),
            "whtc_correction": {"urban": float(eng["WHTC-Urban"]), "rural": float(eng["WHTC-Rural"]),
                                "motorway": float(eng["WHTC-Motorway"])},
        },
        "gearbox": {
            "gears": importer._gears(job, notes),  # with the engineering-mode .vgbs polygons
            "torque_reserve": torque_reserve, "start_torque_reserve": start_reserve, "skip_gears": skip_gears,
            "shift_delay_s": shift_time,
            **importer._shift_strategy_fields(job),  # box type, traction interruption, early upshift
        },
        "final_drive": {"ratio": float(job.axle_ratio), **importer._loss_map(job.axle_loss_map, "axle loss map", notes)},
        "retarder": importer._retarder(job.retarder),
        "auxiliaries": {"power_w": 0.0},
    }
    try:
        importer._accept_vecto_coverage(vehicle, notes)
    except _core.InputError as e:
        files.fail(importer._vecto_field(e.field, job), f"{e.reason} (checked as HES {e.field})")
    vehicle["source"]["import_notes"] = notes
    return vehicle, loading, curb + extra, notes


def _engineering_gearbox_limits(gbx: dict, gpath: Path) -> None:
    """What an engineering-mode .vgbx may ask for that HES does not simulate: refused by field."""
    name = files.file_name(gpath)
    reason = "a torque converter is not simulated by HES (MT or AMT gearboxes without one)"
    converter = gbx.get("TorqueConverter")
    if isinstance(converter, dict) and converter.get("Enabled") is True:
        files.fail(f"{name}: Body.TorqueConverter.Enabled", reason)
    for i, gear in enumerate(gbx.get("Gears") or []):
        if i > 0 and isinstance(gear, dict) and gear.get("TCactive") is True:
            files.fail(f"{name}: Body.Gears[{i}].TCactive", reason)


# VECTO's shift strategy in HES (cpp/src/control/vecto_shift.hpp) has these .vgbx values built
# in, as declaration mode fixes them (notes 5.1); an engineering job that sets others cannot be
# run with it (the HES rules take TqReserve from the file).
_VECTO_STRATEGY_FIXED = (("TqReserve", 20.0, "%"), ("StartSpeed", 2.0, "m/s"), ("StartAcc", 0.6, "m/s2"))


def _vecto_strategy_limits(gbx: dict, gpath: Path) -> list:
    out = []
    for key, fixed, unit in _VECTO_STRATEGY_FIXED:
        value = gbx.get(key)
        if files._is_number(value) and abs(float(value) - fixed) > 1e-9:
            out.append((f"{files.file_name(gpath)}: Body.{key}",
                        f"{float(value):g} {unit} is not simulated with VECTO's shift strategy in HES, which uses "
                        f"VECTO's declaration value {fixed:g} {unit} (--shift-strategy hes takes the file's TqReserve)"))
    return out


def _engineering_aux(job_body: dict, job_path: Path) -> None:
    """Engineering-mode auxiliaries are .vaux efficiency maps driven by a supply power per step
    (Aux_<ID> cycle columns, notes 4.6): HES has no speed-dependent aux map, so a job that lists
    one is refused (a constant power goes into the cycle's Padd column)."""
    aux = job_body.get("Aux", [])
    if not isinstance(aux, list):
        files.fail(f"{files.file_name(job_path)}: Body.Aux", "must be a list")
    for i, entry in enumerate(aux):
        path = entry.get("Path") if isinstance(entry, dict) else None
        if isinstance(path, str) and not files.is_no_file(path):
            files.fail(f"{files.file_name(job_path)}: Body.Aux[{i}].Path",
                       "engineering-mode .vaux auxiliaries (efficiency maps over engine speed) are not simulated by "
                       "HES (nor is a cycle's Padd column other than 0)")
        # 3.0.1's engineering mode takes every entry as a .vaux map; an entry without one (a declaration
        # technology) would have no power in HES, silently: refused.
        files.fail(f"{files.file_name(job_path)}: Body.Aux[{i}]",
                   "an engineering-mode auxiliary without a .vaux file is not simulated by HES (VECTO's engineering "
                   "mode reads each auxiliary's .vaux map; the declaration technology tables apply in declaration "
                   "mode only): remove the entry or set SavedInDeclMode true")


def _vdri_kind(path: Path) -> bool:
    """True for a distance-based .vdri (an s column), False for a time-based one."""
    cycle = files.read_vdri(path)
    if "s" in cycle:
        return True
    if "v" not in cycle:
        files.fail(f"{files.file_name(path)}", "no column 'v' (a driving cycle needs s or t, and v)")
    if "stop" in cycle:
        files.fail(f"{files.file_name(path)}: column stop", "only a distance-based cycle (with s) has stop times")
    return False


def _plan_engineering(job_path, declaration_dir, missions, loadings, allow_outside_refs) -> JobPlan:
    roots = files.reference_roots(job_path, declaration_dir, allow_outside_refs)
    job = files.read_job(job_path, allow_outside_refs=allow_outside_refs, declaration_dir=declaration_dir)
    name = files.file_name(job_path)
    cycles = files.json_value(job.job, "Cycles", job_path, "Body", "list")
    if not cycles:
        files.fail(f"{name}: Body.Cycles", "an engineering-mode job needs at least one driving cycle")
    _engineering_aux(job.job, job_path)
    vacc = job.job.get("VACC")
    vacc_path = None
    if isinstance(vacc, str) and not files.is_no_file(vacc):
        vacc_path = files.resolve(vacc, job_path, "Body.VACC", roots)
        files.read_vacc(vacc_path)  # checked before any run
    vehicle, loading, mass, _ = _engineering_vehicle(job, job_path)  # import notes stay in the vehicle's source
    # The gearbox's own inertia (at its input, notes 4.3), which declaration mode sets to 0.
    gearbox_inertia = _number(job.gearbox, "Inertia", job.files["gearbox"], "Body", minimum=0, default=0.0)
    options = {"gearbox_inertia_kgm2": gearbox_inertia} if gearbox_inertia > 0 else {}
    runs, seen = [], {}
    for i, ref in enumerate(cycles):
        if not isinstance(ref, str):
            files.fail(f"{name}: Body.Cycles[{i}]", "must be a file name")
        path = files.resolve(ref, job_path, f"Body.Cycles[{i}]", roots)
        distance = _vdri_kind(path)
        stem = path.stem
        seen[stem] = seen.get(stem, 0) + 1
        run_name = "".join(c if c.isalnum() or c in "-_." else "_" for c in stem) + (f"_{seen[stem]}" if seen[stem] > 1 else "")
        v = json.loads(json.dumps(vehicle))
        v["name"] = f"{vehicle['name']} / {stem}"
        runs.append(PlannedRun(name=run_name, mission=stem, loading="job", loading_kg=loading, mass_kg=mass, vehicle=v,
                               cycle_path=path, whtc_weights=(1 / 3, 1 / 3, 1 / 3), distance_based=distance,
                               acceleration_limits=vacc_path, model_options=dict(options)))
    runs = _select(runs, missions, None, [r.mission for r in runs], "cycle of this engineering-mode job")
    if loadings:
        files.fail("--loadings", "an engineering-mode job has one loading, its own (Body.Loading of the .vveh)")
    inputs = {str(p): _digest(p) for p in job.all_files()}
    inputs.update({str(r.cycle_path): _digest(r.cycle_path) for r in runs})
    if vacc_path:
        inputs[str(vacc_path)] = _digest(vacc_path)
    return JobPlan(Path(job_path), "engineering", runs, inputs, None, declaration_dir,
                   _vecto_strategy_limits(job.gearbox, job.files["gearbox"]))


# ------------------------------------------------------------------------------------ running

def _time_cycle(path: Path) -> dict:
    """A time-based .vdri as a cycle: t (or the row index at 1 Hz), v, grad; gear imposed if given."""
    cycle = files.read_vdri(path)
    v = np.asarray(cycle["v"], dtype=float)
    t = np.asarray(cycle["t"], dtype=float) if "t" in cycle else np.arange(len(v), dtype=float)
    out = {"time_s": t, "speed_kmh": v, "grade_percent": np.asarray(cycle.get("grad", np.zeros_like(v)), dtype=float)}
    if "gear" in cycle:
        out["gear"] = np.asarray(cycle["gear"], dtype=float)
    for key in ("Padd", "vair_res", "vair_beta") + tuple(k for k in cycle if k.casefold().startswith("aux_")):
        if key in cycle and np.any(np.asarray(cycle[key]) != 0):
            files.fail(f"{files.file_name(path)}: column {key}", "not simulated on a time-based cycle by HES")
    # An imposed engine speed (n) or engine-only columns (Me, Pe) would be ignored: refused.
    for key, what in (("n", "an engine speed imposed by the cycle"), ("Me", "an engine-only torque column"),
                      ("Pe", "an engine-only power column")):
        if key in cycle:
            files.fail(f"{files.file_name(path)}: column {key}", f"{what} is not simulated by HES on a time-based cycle")
    return out


def _cycle_error(path: Path, e) -> None:
    """A cycle error of the core (field 'cycle.gear' or '<path>.Padd', reason '..., row N' with N
    the data row) as this module's messages are: the file's name, its column, the file line."""
    columns = {"time_s": "t", "speed_kmh": "v", "grade_percent": "grad", "gear": "gear"}
    field_name = e.field
    if field_name.startswith(str(path)):
        column = field_name[len(str(path)):].lstrip(".")
    elif field_name.startswith("cycle."):
        column = columns.get(field_name[len("cycle."):], field_name[len("cycle."):])
    else:
        raise e
    reason, where = e.reason, f"column {column}"
    head, sep, row = reason.rpartition(", row ")
    if sep and row.isdigit():
        try:
            lines = files.read_table(path).lines
            if 1 <= int(row) <= len(lines):
                reason, where = head, f"row {lines[int(row) - 1]}, column {column}"
        except _core.InputError:
            pass
    files.fail(f"{files.file_name(path)}: {where}", reason)


def _load_cycle(run: PlannedRun):
    if run.distance_based:
        from .. import vecto  # hes.vecto.mission_cycle: VECTO's distance-based cycle

        if not hasattr(vecto, "mission_cycle"):
            files.fail(files.file_name(run.cycle_path), "a distance-based cycle needs VECTO's driver, which this build of hes lacks")
        try:
            return vecto.mission_cycle(run.cycle_path)
        except _core.InputError as e:
            _cycle_error(run.cycle_path, e)
    return _time_cycle(run.cycle_path)


def _simulate(run: PlannedRun, cycle, shift_strategy, record_steps):
    from ..api import prepare

    options = {**run.model_options, **({"shift_strategy": shift_strategy} if shift_strategy is not None else {})} or None
    prepared = prepare(run.vehicle, model="vecto", model_options=options, whtc_weights_outside_phases=run.whtc_weights)
    kwargs = {}
    if run.distance_based:
        kwargs["driver"] = "vecto"
        if run.acceleration_limits is not None:
            kwargs["acceleration_limits"] = str(run.acceleration_limits)
    return prepared.simulate(cycle, record_steps=record_steps, **kwargs)


def _row(plan: JobPlan, run: PlannedRun, result, error: str | None) -> dict:
    row = {"job": plan.job_path.name, "run": run.name, "mission": run.mission, "cycle": run.cycle_name,
           "loading": run.loading, "status": "Success" if error is None else "Aborted", "error": error or "",
           "loading_kg": run.loading_kg, "mass_kg": run.mass_kg, "total_mass_kg": run.mass_kg + run.loading_kg}
    warnings = list(run.notes)
    if result is not None:
        s = result.summary
        km, hours = s["distance_km"], s["duration_s"] / 3600
        tonnes = run.loading_kg / 1000
        fc_map = s["fuel_map_g"] / km if km > 0 else math.nan
        fc_final = s["fuel_g"] / km if km > 0 else math.nan
        energy = s["energy_kwh"]
        row.update({
            "time_s": s["duration_s"], "distance_km": km, "speed_kmh": s["mean_speed_kmh"],
            "fc_map_g_per_h": s["fuel_map_g"] / hours if hours > 0 else math.nan, "fc_map_g_per_km": fc_map,
            "fc_whtcc_g_per_km": fc_final, "fc_final_g_per_km": fc_final,
            "fc_final_l_per_100km": fc_final / FUEL_DENSITY_KG_PER_L / 10,
            "fc_final_l_per_100tkm": fc_final / FUEL_DENSITY_KG_PER_L / 10 / tonnes if tonnes > 0 else math.nan,
            "co2_g_per_km": s["co2_g_per_km"],
            "co2_g_per_tkm": s["co2_g_per_km"] / tonnes if tonnes > 0 else math.nan,
            **{col: float(sum(energy.get(t, 0.0) for t in terms)) for col, terms in ENERGY_COLUMNS.items()},
            "reduced_speed_time_s": s["reduced_speed"]["time_s"], "gear_shifts": s.get("gear_shifts", math.nan),
        })
        warnings += list(s.get("warnings", []) or result.document.get("warnings", []) or [])
    row["warnings"] = " / ".join(warnings)
    return row, warnings


# The distance-based loop's InputErrors about a run, not about an input (cpp/src/simulate_distance.cpp).
_RUN_FAILURES = ("the vehicle cannot drive off", "the vehicle does not reach the end of the cycle")


def execute(plan: JobPlan, *, shift_strategy=None, record_steps=True, workers=None) -> JobRun:
    """Simulates every planned run on a thread pool (the core releases the GIL)."""
    # VECTO's missions run as VECTO runs them: its driver and its shift strategy, unless asked otherwise.
    shift_strategy = DEFAULT_SHIFT_STRATEGY if shift_strategy is None else shift_strategy
    if shift_strategy not in SHIFT_STRATEGIES:
        files.fail("--shift-strategy", f"must be one of {', '.join(SHIFT_STRATEGIES)}, got {files.show(shift_strategy)}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        files.fail("--workers", f"must be a whole number >= 1, got {workers!r}")
    if not plan.runs:
        files.fail(str(plan.job_path), "no run to simulate")
    if shift_strategy == "vecto" and plan.vecto_strategy_limits:
        files.fail(*plan.vecto_strategy_limits[0])
    cycles = {}
    for run in plan.runs:  # every cycle read and checked before the first simulation
        if run.cycle_path not in cycles:
            cycles[run.cycle_path] = _load_cycle(run)

    def one(run):
        start = time.perf_counter()
        try:
            result, error = _simulate(run, cycles[run.cycle_path], shift_strategy, record_steps), None
        except _core.InputError as e:
            if not e.reason.startswith(_RUN_FAILURES):  # inputs were checked before: this is bad input
                if e.field.startswith("cycle."):  # a time cycle the core refuses with this vehicle (a gear)
                    _cycle_error(run.cycle_path, e)
                raise
            # The run could not be driven to the cycle's end (the inputs are valid): this run aborts, as
            # in VECTO's Status column, and the others go on.
            result, error = None, f"{files.file_name(run.cycle_path)}: {e.reason}"
        except (_core.DivergedError, RuntimeError) as e:  # the run failed; the others go on (as VECTO's Aborted)
            result, error = None, str(e).splitlines()[0] if str(e) else type(e).__name__
        return result, error, time.perf_counter() - start

    count = workers or min(len(plan.runs), os.cpu_count() or 1)
    wall = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(max_workers=count) as pool:
        done = list(pool.map(one, plan.runs))
    wall = time.perf_counter() - wall
    rows, steps, results, run_docs, warnings = [], {}, {}, [], {}
    for run, (result, error, seconds) in zip(plan.runs, done):
        row, warnings[run.name] = _row(plan, run, result, error)
        rows.append(row)
        if result is not None:
            results[run.name] = result
            if record_steps and result.steps is not None:
                steps[run.name] = result.steps
        run_docs.append({"run": run.name, "mission": run.mission, "loading": run.loading, "loading_kg": run.loading_kg,
                         "cycle": str(run.cycle_path), "distance_based": run.distance_based,
                         "driver": "vecto" if run.distance_based else "trace",
                         "acceleration_limits": str(run.acceleration_limits) if run.acceleration_limits else "declaration Truck.vacc",
                         "whtc_weights": list(run.whtc_weights), "status": rows[-1]["status"], "error": error,
                         "wall_time_s": seconds, "warnings": warnings[run.name],
                         "import_notes": run.vehicle.get("source", {}).get("import_notes", []),
                         "options": result.document.get("options") if result is not None else None})
    summary = pd.DataFrame(rows)
    for column in SUMMARY_COLUMNS:
        if column not in summary.columns:
            summary[column] = math.nan
    summary = summary[list(SUMMARY_COLUMNS)]
    document = {
        "tool": {"name": "hes", "version": _core.version()},
        "command": "hes vecto run", "job": str(plan.job_path), "mode": plan.mode, "hdv_class": str(plan.hdv_class) if plan.hdv_class is not None else None,
        "declaration_dir": str(plan.declaration_dir) if plan.declaration_dir else None,
        "options": {"model": "vecto", "shift_strategy": shift_strategy, "record_steps": bool(record_steps),
                    "workers": count},
        "inputs_sha256": plan.inputs,
        "vsum_columns": VSUM_COLUMNS,
        "wall_time_s": wall,
        "runs": run_docs,
    }
    return JobRun(plan, summary, steps, results, document, warnings)


def run_job(job_path, declaration_dir=None, *, out=None, missions=None, loadings=None, shift_strategy=None,
            record_steps=True, allow_outside_refs=False, workers=None) -> JobRun:
    """Every mission and loading of a declaration job (VECTO's segment rules), or the listed
    cycles of an engineering-mode job, simulated with the VECTO-parity model; with `out`, the
    outputs are written there (summary.csv, summary.parquet with pyarrow, steps/<run>.csv, run.json).
    Bad input raises hes.InputError before any simulation."""
    if out is not None:
        files.check_out_dir(out)
    for name, value in (("--missions", missions), ("--loadings", loadings)):
        if value is not None and (isinstance(value, str) or not all(isinstance(v, str) for v in value)):
            files.fail(name, "must be a list of names")
    plan = plan_job(job_path, declaration_dir, missions=missions, loadings=loadings, allow_outside_refs=allow_outside_refs)
    if out is not None:
        _check_outputs(plan, out, record_steps)
    job_run = execute(plan, shift_strategy=shift_strategy, record_steps=record_steps, workers=workers)
    if out is not None:
        write_outputs(job_run, out)
    return job_run


# ------------------------------------------------------------------------------------ outputs

def _output_paths(plan: JobPlan, out, record_steps) -> list:
    out = Path(out)
    paths = [out / "summary.csv", out / "summary.parquet", out / "run.json"]
    if record_steps:
        paths += [out / "steps" / f"{r.name}.csv" for r in plan.runs]
    return paths


def _check_outputs(plan: JobPlan, out, record_steps) -> None:
    for path in _output_paths(plan, out, record_steps):
        files.check_not_input(path, plan.inputs)


def _pyarrow_available() -> bool:
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def output_items(job_run: JobRun, out: Path):
    """The job's outputs for hes.outputs.write_all: (items in rename order, stale files to remove,
    the paths as run.json lists them). The step tables first, summary.parquet and summary.csv
    after them, run.json (which lists the outputs) last."""
    from ..outputs import text_writer

    record_steps = bool(job_run.steps)
    summary = job_run.summary
    items, step_paths = [], []
    for name, steps in job_run.steps.items():
        path = out / "steps" / f"{name}.csv"
        items.append((path, lambda p, s=steps: s.to_csv(p, index=False, float_format="%.10g")))
        step_paths.append(path)
    # Under --no-steps an older run's step tables of these runs must not sit beside the new summary.
    stale = [] if record_steps else [out / "steps" / f"{r.name}.csv" for r in job_run.plan.runs]
    summaries = [(out / "summary.csv", lambda p: summary.to_csv(p, index=False, float_format="%.10g"))]
    if _pyarrow_available():
        summaries.append((out / "summary.parquet", lambda p: summary.to_parquet(p, index=False)))
    written = [p for p, _ in summaries] + step_paths + [out / "run.json"]
    document = dict(job_run.document, outputs=[str(p.relative_to(out)) for p in written])
    text = json.dumps(document, indent=1, default=str) + "\n"
    items += list(reversed(summaries)) + [(out / "run.json", text_writer(text))]
    return items, stale, written


def write_outputs(job_run: JobRun, out_dir) -> list:
    """Every output of the job, all or nothing (docs/robustness.md rule 3): each file is written to
    a temporary beside it (checked write, flush, fsync) and only when all are written are they
    renamed (output_items' order). A failed write (OutputError, exit 4) leaves the folder as it was."""
    from ..outputs import write_all

    out = files.check_out_dir(out_dir)
    _check_outputs(job_run.plan, out, bool(job_run.steps))
    items, stale, written = output_items(job_run, out)
    write_all(items, stale=stale)
    return written


def summary_text(job_run: JobRun) -> str:
    """The summary table for a terminal: one line per run."""
    lines = [f"{job_run.plan.job_path.name}: {len(job_run.summary)} runs ({job_run.plan.mode} mode"
             + (f", HDV class {job_run.plan.hdv_class}" if job_run.plan.hdv_class is not None else "") + ")", "",
             "| run | cycle | loading [kg] | status | distance [km] | time [s] | speed [km/h] | FC-Final [g/km] | CO2 [g/km] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in job_run.summary.iterrows():
        if r["status"] == "Success":
            lines.append(f"| {r['run']} | {r['cycle']} | {r['loading_kg']:.2f} | Success | {r['distance_km']:.3f} | "
                         f"{r['time_s']:.1f} | {r['speed_kmh']:.2f} | {r['fc_final_g_per_km']:.2f} | {r['co2_g_per_km']:.2f} |")
        else:
            lines.append(f"| {r['run']} | {r['cycle']} | {r['loading_kg']:.2f} | Aborted: {r['error'][:80]} | | | | | |")
    return "\n".join(lines) + "\n"
