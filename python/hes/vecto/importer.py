"""A VECTO declaration job -> native HES vehicles, one per mission and loading (empty,
reference, full as VECTO 3.0.1 defines them). The native format stays the one format the core
reads: everything VECTO-specific is resolved here from the job and the declaration tables."""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import _core
from . import declaration as decl
from . import files

CATEGORIES = {"RigidTruck": "rigid_truck", "Tractor": "tractor", "CityBus": "bus", "InterurbanBus": "bus", "Coach": "bus"}
LOADINGS = ("empty", "reference", "full")
# GearboxType values VECTO 3.0.x writes (AT in 2.2's files); HES simulates MT and AMT.
VECTO_GEARBOX_TYPES = ("MT", "AMT", "AT", "ATSerial", "ATPowerSplit", "Custom")


@dataclass
class ImportedRun:
    mission: str            # e.g. "LongHaul"
    loading: str            # empty, reference or full
    payload_kg: float
    vehicle: dict           # native vehicle file content
    whtc_weights: tuple     # the mission's (urban, rural, motorway) WHTC weights
    cycle_path: Path        # the mission's distance-based cycle in the declaration folder
    hdv_class: object = None
    sources: dict = field(default_factory=dict)  # file -> sha256

    @property
    def name(self) -> str:
        return f"{self.mission}_{self.loading}"


def _cda(vehicle: dict, hdv_class, mission: str) -> float:
    """CdA2 (without trailer) applies to classes 4 and 9 on the missions other than Long Haul (notes 1.3)."""
    if str(hdv_class) in ("4", "9") and mission != "LongHaul" and vehicle.get("CdA2"):
        return float(vehicle["CdA2"])
    return float(vehicle["CdA"])


def _rows(points: dict, speed: str, torque: str, value: str) -> dict:
    """Map points sorted into rows of increasing speed, torques increasing within a row."""
    order = sorted(range(len(points[speed])), key=lambda i: (points[speed][i], points[torque][i]))
    return {k: [float(points[k][i]) for i in order] for k in (speed, torque, value)}


def _loss_map(entry: dict, where: str, notes: list) -> dict:
    """VECTO loss maps are scattered points; our rows need two points each. A point alone at its
    speed is moved to the nearest row that lacks its torque (the 12t example has one such
    point, 1250 rpm beside the 1200 rpm row that misses it), else dropped; both are noted."""
    if "efficiency" in entry:
        return {"efficiency": float(entry["efficiency"])}
    points = _rows(entry, "input_speed_rpm", "input_torque_nm", "torque_loss_nm")
    speeds = points["input_speed_rpm"]
    count = {n: speeds.count(n) for n in speeds}
    rows = sorted(n for n, c in count.items() if c >= 2)
    kept = {"input_speed_rpm": [], "input_torque_nm": [], "torque_loss_nm": []}
    for n, t, loss in zip(speeds, points["input_torque_nm"], points["torque_loss_nm"]):
        if count[n] < 2:
            target = min(rows, key=lambda r: abs(r - n)) if rows else None
            taken = target is not None and all(not (n2 == target and t2 == t) for n2, t2 in zip(speeds, points["input_torque_nm"]))
            notes.append(f"{where}: point ({n:g} rpm, {t:g} Nm) alone at its speed: "
                         + (f"moved to the {target:g} rpm row" if taken else "dropped"))
            if not taken:
                continue
            n = target
        kept["input_speed_rpm"].append(n)
        kept["input_torque_nm"].append(t)
        kept["torque_loss_nm"].append(loss)
    return {"loss_map": _rows(kept, "input_speed_rpm", "input_torque_nm", "torque_loss_nm")}


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_job(job_path, declaration_dir=None, *, allow_outside_refs: bool = False) -> list[ImportedRun]:
    """Every (mission, loading) run the job implies, as native vehicles (dicts). The VECTO
    declaration folder (segment table, wheels, aux tables) is `declaration_dir`, else the
    environment variable HES_VECTO_DECLARATION. The job's references must stay inside its
    folder or the declaration folder unless allow_outside_refs."""
    job_file = Path(job_path)
    if not job_file.is_file():  # the job first: a missing job is not a missing declaration folder
        why = ("a folder, not a job file" if job_file.is_dir() else "not a regular file" if job_file.exists()
               else "no such file")
        files.fail("job file", f"cannot open {files.show(job_path, 200)} ({why})")
    declaration_dir = declaration_dir or os.environ.get("HES_VECTO_DECLARATION")
    if not declaration_dir:
        files.fail("declaration", "a VECTO declaration folder is needed (segment table, wheels, aux tables): "
                                               "pass it or set HES_VECTO_DECLARATION")
    job = files.read_job(job_path, allow_outside_refs=allow_outside_refs, declaration_dir=declaration_dir)
    tables = decl.Declaration(declaration_dir)
    try:
        return _runs(job, job_path, tables)
    except _core.InputError as e:  # the declaration tables name vehicle fields "vehicle: X"
        if e.field.startswith("vehicle: "):
            key = e.field[len("vehicle: "):]
            key = "AxleConfig.Axles[].Wheels" if key == "Wheels" else key
            files.fail(f"{files.file_name(job.files['vehicle'])}: Body.{key}", e.reason)
        raise


def vehicle_category(veh: dict, vehicle_path) -> str:
    """The .vveh's VehCat, one of VECTO's categories (else one line naming them)."""
    category = veh["VehCat"]
    if category not in CATEGORIES:
        files.fail(f"{files.file_name(vehicle_path)}: Body.VehCat",
                   f"unsupported category {files.show(category)} (VECTO's are {', '.join(CATEGORIES)})")
    return category


def _runs(job, job_path, tables) -> list[ImportedRun]:
    veh, eng = job.vehicle, job.engine
    category = vehicle_category(veh, job.files["vehicle"])
    axle_config = veh["AxleConfig"]
    axles = axle_config["Axles"]
    gvw_kg = float(veh["MassMax"]) * 1000.0
    segment = tables.segment(category, axle_config["Type"], gvw_kg / 1000.0)
    # Declaration rdyn: the tyre of the second (powered) axle with the rim factor (notes 3.5).
    powered = axles[1] if len(axles) > 1 else axles[0]
    rdyn_m = tables.dynamic_radius_m(powered["Wheels"], veh["Rim"])
    technologies = decl.aux_technologies(job.job)
    sources = {str(p): _digest(p) for p in job.all_files()}
    inertia = files.json_value(eng, "Inertia", job.files["engine"], "Body", default=0.0)
    inertia = inertia or 1.71 + 0.27 * float(eng["Displacement"]) / 1000
    if veh.get("CdA2") is not None:
        files.json_value(veh, "CdA2", job.files["vehicle"], "Body")
    model_name = eng.get("ModelName") if isinstance(eng.get("ModelName"), str) and eng.get("ModelName").strip() else None

    full_load = _declaration_full_load(job.full_load, tables.pt1())
    mode_notes = []
    if job.job.get("SavedInDeclMode") is False:  # VECTO too runs such a job in declaration mode when asked
        mode_notes.append(f"{files.file_name(job.path)}: saved in engineering mode (SavedInDeclMode false); imported by "
                          f"the declaration rules (segment, loadings, declaration rdyn and aux); hes vecto run runs its "
                          f"own cycles and loading")
    runs = []
    for mission in segment.missions:
        trailer_axles = mission.trailer_axle_count
        # As 3.0.1 (DeclarationDataAdapter.CreateVehicleData): fewer axles than the segment's load
        # shares is an error; axles beyond them are not part of the vehicle (rolling resistance and
        # wheel inertia alike).
        needed = len(mission.truck_axle_shares)
        if len(axles) < needed:
            files.fail(f"{files.file_name(job.files['vehicle'])}: Body.AxleConfig.Axles",
                       f"{len(axles)} axles given, HDV class {segment.hdv_class} ({axle_config['Type']}) needs {needed} "
                       f"(one per axle load share of the segment table)")
        used_axles = axles[:needed]
        wheels_inertia = tables.reduced_mass_kg(used_axles, rdyn_m, trailer_axles) * rdyn_m * rdyn_m
        axle_list = [{"rrc_iso": float(a["RRCISO"]), "fz_iso_n": float(a["FzISO"]), "tyres": 4 if a["TwinTyres"] else 2,
                      "load_share": float(s)} for a, s in zip(used_axles, mission.truck_axle_shares)]
        if trailer_axles:
            share = mission.trailer_axle_share / trailer_axles
            axle_list += [{"rrc_iso": decl.TRAILER_RRC, "fz_iso_n": decl.TRAILER_FZ_ISO_N, "tyres": 2, "load_share": share}
                          for _ in range(trailer_axles)]
        total_share = sum(a["load_share"] for a in axle_list)
        for a in axle_list:  # the table's percentages may not add to exactly 100
            a["load_share"] /= total_share
        # The paper's HES takes one coefficient: the load-share weighted ISO values.
        rrc_weighted = sum(a["load_share"] * a["rrc_iso"] for a in axle_list)
        curb_kg = float(veh["CurbWeight"]) + mission.extra_mass_kg
        loadings = mission.loadings(float(veh["CurbWeight"]), gvw_kg)
        full_kg = loadings["full"]
        aux = tables.aux_power_w(segment.hdv_class, mission, technologies)
        for loading in LOADINGS:
            payload = loadings[loading]
            notes: list = list(mode_notes)
            if len(axles) > needed:
                notes.append(f"Body.AxleConfig.Axles: {len(axles) - needed} axle(s) beyond the {needed} of HDV class "
                             f"{segment.hdv_class} ({axle_config['Type']}) not used, as VECTO 3.0.1 does")
            vehicle = {
                "format": "hes-vehicle",
                "format_version": 1,
                "name": f"{(model_name or Path(job_path).stem)[:200]} / {mission.name} / {loading} loading",
                "description": f"Imported from VECTO job {Path(job_path).name}: HDV class {segment.hdv_class}, "
                               f"mission {mission.name}, {loading} loading ({payload:.2f} kg)",
                "source": {"vecto_job": str(job_path), "hdv_class": str(segment.hdv_class), "mission": mission.name,
                           "loading": loading, "payload_kg": payload, "whtc_mission_weights": list(tables.whtc_weights(mission)),
                           "aux_power_w": aux, "files_sha256": sources},
                "vehicle": {
                    "category": CATEGORIES[category],
                    "curb_mass_kg": curb_kg,
                    "max_payload_kg": max(full_kg, payload),
                    "payload_fraction": payload / max(full_kg, payload) if max(full_kg, payload) > 0 else 0.0,
                    "cda_m2": _cda(veh, segment.hdv_class, mission.name),
                    "crosswind_correction": "vecto_declaration",
                    "rolling_resistance_coefficient": rrc_weighted,
                    "tyre_dynamic_radius_m": rdyn_m,
                    "wheels_inertia_kgm2": wheels_inertia,
                    "axles": axle_list,
                },
                "engine": {
                    "fuel": "diesel",
                    "displacement_cm3": float(eng["Displacement"]),
                    "idle_speed_rpm": float(eng["IdlingSpeed"]),
                    "inertia_kgm2": inertia,
                    "full_load_curve": full_load,
                    "fuel_map": _rows(job.fuel_map, "speed_rpm", "torque_nm", "fuel_g_per_h"),
                    "whtc_correction": {"urban": float(eng["WHTC-Urban"]), "rural": float(eng["WHTC-Rural"]),
                                        "motorway": float(eng["WHTC-Motorway"])},
                },
                "gearbox": {
                    "gears": _gears(job, notes),
                    "torque_reserve": 0.2,
                    "shift_delay_s": 2.0,
                    **_shift_strategy_fields(job),
                },
                "final_drive": {"ratio": float(job.axle_ratio), **_loss_map(job.axle_loss_map, "axle loss map", notes)},
                "retarder": _retarder(job.retarder),
                "auxiliaries": {"power_w": aux["total"]},
            }
            try:
                _accept_vecto_coverage(vehicle, notes)
            except _core.InputError as e:  # name the VECTO file and field the value came from
                files.fail(_vecto_field(e.field, job), f"{e.reason} (checked as HES {e.field})")
            vehicle["source"]["import_notes"] = notes
            runs.append(ImportedRun(mission.name, loading, payload, vehicle, tuple(tables.whtc_weights(mission)),
                                    mission.cycle_path, segment.hdv_class, sources))
    return runs


def _declaration_full_load(curve: dict, pt1: dict) -> dict:
    """The engine's full-load and drag curve with the PT1 time constants 3.0.1 uses in declaration
    mode: the declaration PT1.csv, not the .vfld's 4th column (notes 1.5), taken at the curve's own
    speeds (the native format has one PT1 value per curve point; adding the table's speeds as
    points would move the curve's interpolation by rounding). Exact at the table's speeds the curve
    has; between them linear (the 40 t's curve lacks 1500 and 1750 rpm: 0.403 s at 1500 rpm where
    the table gives 0.43). Outside the table its end values hold
    (it is flat above 2000 rpm; engines idle above its first speed, 400 rpm)."""
    out = {key: [float(x) for x in curve[key]] for key in ("speed_rpm", "full_load_torque_nm", "drag_torque_nm")}
    out["pt1_s"] = np.interp(out["speed_rpm"], pt1["speed_rpm"], pt1["pt1_s"]).tolist()
    return out


def _shift_strategy_fields(job) -> dict:
    """What VECTO's shift strategy needs from the .vgbx (notes 5.1): the box type; in declaration
    mode its fixed traction interruption (MT 2 s, AMT 1 s) and early upshift (AMT only), in
    engineering mode the file's TracInt and EaryShiftUp; per gear a given .vgbs polygon, which
    3.0.1 uses in engineering mode only."""
    gbx, path = job.gearbox, job.files["gearbox"]
    kind = files.json_value(gbx, "GearboxType", path, "Body", "string", default="AMT")
    if kind not in ("MT", "AMT"):
        known = kind in VECTO_GEARBOX_TYPES
        files.fail(f"{files.file_name(path)}: Body.GearboxType",
                   f"{files.show(kind, 20)} is " + ("a VECTO gearbox type HES does not simulate (torque-converter "
                                                     "automatics and custom boxes); HES simulates MT and AMT" if known else
                                                     f"not a VECTO gearbox type ({', '.join(VECTO_GEARBOX_TYPES)}); "
                                                     f"HES simulates MT and AMT"))
    declaration = bool(gbx.get("SavedInDeclMode", True))
    fields = {"type": kind.lower()}
    if declaration:
        fields["traction_interruption_s"] = 2.0 if kind == "MT" else 1.0
        fields["early_upshift"] = kind == "AMT"
    else:
        fields["traction_interruption_s"] = files.json_value(gbx, "TracInt", path, "Body", default=2.0 if kind == "MT" else 1.0)
        fields["early_upshift"] = bool(files.json_value(gbx, "EaryShiftUp", path, "Body", "bool", default=kind == "AMT"))
    return fields


def _check_gear_full_loads(job, notes) -> None:
    """A gear's own full-load curve (.vgbx Gears[i].FullLoadCurve) limits the engine's torque in
    that gear and shapes its shift polygons (3.0.1 takes the point-wise minimum, notes 5.2). HES
    has no per-gear limit: a curve at or above the engine's over the engine's speeds changes
    nothing and is noted; one below it anywhere is refused, never ignored."""
    engine = job.full_load
    for i, curve in enumerate(job.gear_full_loads):
        if curve is None:
            continue
        speeds = sorted(set(engine["speed_rpm"]) | {n for n in curve["speed_rpm"]
                                                    if engine["speed_rpm"][0] <= n <= engine["speed_rpm"][-1]})
        order = np.argsort(curve["speed_rpm"])
        gear = np.interp(speeds, np.asarray(curve["speed_rpm"])[order], np.asarray(curve["full_load_torque_nm"])[order])
        own = np.interp(speeds, engine["speed_rpm"], engine["full_load_torque_nm"])
        label = f"{files.file_name(job.files['gearbox'])}: Body.Gears[{i + 1}].FullLoadCurve"
        if np.any(gear < own - 1e-9):
            at = int(np.argmax(own - gear))
            files.fail(label, f"limits the engine's torque in gear {i + 1} ({gear[at]:g} Nm at {speeds[at]:g} rpm, the engine "
                              f"gives {own[at]:g} Nm): a gear's own full-load curve is not simulated by HES")
        notes.append(f"{label}: at or above the engine's full load everywhere, so it changes nothing")


def _gears(job, notes) -> list:
    declaration = bool(job.gearbox.get("SavedInDeclMode", True))
    _check_gear_full_loads(job, notes)
    gears = []
    for i, (r, m) in enumerate(zip(job.gear_ratios, job.gear_loss_maps)):
        gear = {"ratio": float(r), **_loss_map(m, f"gear {i + 1} loss map", notes)}
        polygon = job.gear_shift_polygons[i] if i < len(job.gear_shift_polygons) else None
        if polygon is not None and not declaration:
            gear["shift_polygon"] = {k: [float(x) for x in v] for k, v in polygon.items()}
        gears.append(gear)
    return gears


def _vecto_field(native: str, job) -> str:
    """The VECTO file (and JSON field) a value of the imported native vehicle came from."""
    def name(role, key=None):
        path = job.files.get(role)
        label = files.file_name(path) if path else role
        return f"{label}: {key}" if key else label

    engine_keys = {"displacement_cm3": "Body.Displacement", "idle_speed_rpm": "Body.IdlingSpeed",
                   "inertia_kgm2": "Body.Inertia", "whtc_correction.urban": "Body.WHTC-Urban",
                   "whtc_correction.rural": "Body.WHTC-Rural", "whtc_correction.motorway": "Body.WHTC-Motorway"}
    vehicle_keys = {"curb_mass_kg": "Body.CurbWeight", "cda_m2": "Body.CdA", "max_payload_kg": "Body.MassMax",
                    "payload_fraction": "Body.MassMax", "tyre_dynamic_radius_m": "Body.AxleConfig.Axles[1].Wheels and Body.Rim",
                    "wheels_inertia_kgm2": "Body.AxleConfig.Axles[].Wheels", "rolling_resistance_coefficient": "Body.AxleConfig.Axles[].RRCISO"}
    if native.startswith("engine.full_load_curve"):
        return name("full load")
    if native.startswith("engine.fuel_map"):
        return name("fuel map")
    for key, where in engine_keys.items():
        if native.startswith("engine." + key):
            return name("engine", where)
    for key, where in vehicle_keys.items():
        if native.startswith("vehicle." + key):
            return name("vehicle", where)
    if native.startswith("vehicle.axles["):
        return name("vehicle", "Body.AxleConfig.Axles[" + native[len("vehicle.axles["):].split("]")[0] + "]")
    if native.startswith("gearbox.gears["):
        i = int(native[len("gearbox.gears["):].split("]")[0]) if native[len("gearbox.gears["):].split("]")[0].isdigit() else None
        if i is not None and ".loss_map" in native and f"gear {i + 1} loss map" in job.files:
            return name(f"gear {i + 1} loss map")
        if i is not None and ".shift_polygon" in native and f"gear {i + 1} shift polygon" in job.files:
            columns = {"engine_torque_nm": "engine torque", "downshift_rpm": "downshift rpm", "upshift_rpm": "upshift rpm"}
            column = columns.get(native.rsplit(".", 1)[-1])
            return name(f"gear {i + 1} shift polygon") + (f": column {column}" if column else "")
        if i is not None:
            return name("gearbox", f"Body.Gears[{i + 1}]")
    if native.startswith("final_drive.loss_map") and "axle loss map" in job.files:
        return name("axle loss map")
    if native.startswith("final_drive") or native.startswith("gearbox"):
        return name("gearbox", "Body.Gears[0]" if native.startswith("final_drive") else "Body.Gears")
    if native.startswith("retarder") and "retarder loss map" in job.files:
        return name("retarder loss map")
    if native == "name" and isinstance(job.engine.get("ModelName"), str) and job.engine["ModelName"].strip():
        return name("engine", "Body.ModelName")  # the imported name starts with it
    return f"{files.file_name(job.path)} (imported vehicle)"


def _map_at(vehicle: dict, field: str):
    """The map object a core error field points at, e.g. gearbox.gears[3].loss_map.input_torque_nm."""
    if field.startswith("engine.fuel_map"):
        return vehicle["engine"]["fuel_map"]
    if field.startswith("final_drive.loss_map"):
        return vehicle["final_drive"]["loss_map"]
    if field.startswith("gearbox.gears[") and ".loss_map" in field:
        return vehicle["gearbox"]["gears"][int(field[len("gearbox.gears["):field.index("]")])]["loss_map"]
    return None


def _accept_vecto_coverage(vehicle: dict, notes: list) -> None:
    """VECTO accepts maps that do not cover the whole engine range (it applies no loss, or
    yields no fuel value, outside them); the native format requires coverage unless a map says
    "coverage": "partial". Mark exactly the maps the core's validation finds short, and note it."""
    for _ in range(32):
        try:
            _core.load_vehicle_json(json.dumps(vehicle))
            return
        except _core.InputError as e:
            target = _map_at(vehicle, e.field)
            coverage_problem = any(w in e.reason for w in ("must cover", "must reach"))
            if target is None or not coverage_problem or target.get("coverage") == "partial":
                raise
            target["coverage"] = "partial"
            notes.append(f"{e.field.rsplit('.', 1)[0]}: does not cover the engine's range ({e.reason}); "
                         f"kept as VECTO reads it (coverage partial)")


def _retarder(retarder) -> dict:
    """3.0.1 puts a Primary retarder between axle and gearbox and a Secondary one between gearbox
    and clutch, and ignores the ratio (notes 4.4): imported as 3.0.1 simulates it."""
    if not retarder or retarder.get("type") in (None, "None", "LossesIncludedInTransmission"):
        return {"type": "none"}
    position = "gearbox_output" if retarder["type"] == "Primary" else "gearbox_input"
    curve = retarder["loss_map"]
    return {"type": position, "ratio": 1.0, "loss_curve": {"speed_rpm": list(map(float, curve["speed_rpm"])),
                                                            "loss_torque_nm": list(map(float, curve["loss_torque_nm"]))}}


def write_imported(runs: list[ImportedRun], out_dir) -> list[Path]:
    """Writes <out>/<mission>_<loading>.json for each run; each file is validated by the core
    before any is written, and the set is written all or nothing (hes.outputs.write_all)."""
    out = files.check_out_dir(out_dir)
    inputs = [p for run in runs for p in run.sources]
    texts = []
    for run in runs:
        text = json.dumps(run.vehicle, indent=1) + "\n"
        _core.load_vehicle_json(text)  # the core's validation, before anything is written
        files.check_not_input(out / f"{run.name}.json", inputs)
        texts.append((out / f"{run.name}.json", text))
    # All or nothing (docs/robustness.md rule 3): every file to a temporary first (checked write,
    # flush, fsync), renamed only when all are written; a failed write leaves the folder as it was.
    from ..outputs import text_writer, write_all

    write_all([(path, text_writer(text)) for path, text in texts])
    return [path for path, _ in texts]
