"""Certification runs (paper sections 2.4.1 and 3.3; docs/certification.md): the vehicle at the
standard loading over the three K-WHVC phases, weighted with the Table 2 factors of its type.

    import hes
    c = hes.certify()                    # embedded default truck, embedded demonstration cycle
    c.weighted["co2_g_per_km"], c.factor_set.ratio(), c.loading, c.phases["urban"]
    c.write("out/cert")                  # certificate.json, report.html, summary.json, steps.csv
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .. import _core, api as _api, cycles as _cycles, road_loads as _road_loads, weighting as _weighting
from ..api import Result, load_cycle, path_label, simulate

DEMO_CYCLE_NOTE = ("synthetic demonstration cycle (urban/rural/motorway phases matching the published WHVC phase "
                   "statistics), NOT the regulatory K-WHVC trace: the weighted figure shows the method, it is not a "
                   "certified value; pass the official K-WHVC trace as the cycle for one")
CERTIFICATE_FORMAT = "hes-certificate"
CERTIFICATE_VERSION = 1


def _input_error(e: _weighting.WeightingError):
    _core.raise_input_error(e.field, e.reason)


def _vehicle_source(vehicle: Any) -> tuple[dict, dict]:
    """The vehicle as a dict and its input record (role, source, sha256 of the bytes given)."""
    text, source = _api.vehicle_input(vehicle)
    if not isinstance(vehicle, dict):
        # The core reads the bytes first: its rules on encoding, duplicated keys and numbers beyond a
        # double (docs/robustness.md) hold here too; a file that certification may complete (a
        # missing CdA or RRC, eq. 22/23) gets past only that check.
        try:
            _core.load_vehicle_json(text)
        except _core.InputError as e:
            if not (e.reason.startswith("missing") and e.field in ("vehicle.cda_m2", "vehicle.rolling_resistance_coefficient")):
                raise
    try:
        data = json.loads(text.decode("utf-8-sig"))  # a byte-order mark, as the core allows it
    except ValueError:
        _core.load_vehicle_json(text)  # the core's one-line JSON error
        raise
    if not isinstance(data, dict):
        _core.load_vehicle_json(text)
    return data, {"role": "vehicle", "source": source, "sha256": hashlib.sha256(text).hexdigest()}


def _cycle_record(cycle: Any) -> dict | None:
    if cycle is None:
        text = _core.default_cycle_csv()
        return {"role": "cycle", "source": "embedded:" + _core.default_cycle_name(), "sha256": hashlib.sha256(text).hexdigest()}
    if isinstance(cycle, (str, os.PathLike)):
        text = _api._read(cycle, "cycle")  # the size limit and messages of hes.simulate
        return {"role": "cycle", "source": path_label(cycle), "sha256": hashlib.sha256(text).hexdigest()}
    return None  # DataFrame or dict: the run's own digest (summary.json) records it


@dataclass
class Certificate:
    """A certification run: the weighted result, how it was formed, and the run behind it."""

    weighted: dict
    factor_set: _weighting.FactorSet
    loading: dict
    phases: dict
    result: Result
    document: dict = field(repr=False)
    vehicle_dict: dict = field(repr=False, default=None)
    cycle_frame: Any = field(repr=False, default=None)  # the real-road cycle (DataFrame) when smoothed

    def write(self, out_dir: os.PathLike | str, *, report: bool = True) -> list[str]:
        """Writes certificate.json, report.html (unless report=False), summary.json and steps.csv.

        Every file's text is made first and written to a temporary file (checked write, flush,
        fsync); only then are they renamed: steps.csv, summary.json, report.html, certificate.json
        last (docs/robustness.md rule 3). A failure (OutputError) leaves the folder as it was.
        Without a report an older report.html is removed (it would describe another run)."""
        files = []
        if report:
            from .report import html_report

            files.append(("report.html", html_report(self)))
        files.append(("certificate.json", json.dumps(self.document, indent=1) + "\n"))
        self.result._output.write(os.fsencode(out_dir), files)
        if not report:
            from ..outputs import remove_stale

            remove_stale(os.path.join(out_dir, "report.html"))
        return [os.path.join(out_dir, name) for name, _ in reversed(files)]

    def text(self) -> str:
        """The human summary `hes certify` prints."""
        from .cli import certificate_text

        return certificate_text(self)


def _loading(vehicle_dict: dict, core_vehicle, payload_fraction, passengers) -> dict:
    v = vehicle_dict.get("vehicle", {})
    standard_pf, standard_pn = _weighting.STANDARD_PAYLOAD_FRACTION, 0
    pf = standard_pf if payload_fraction is None else float(payload_fraction)
    pn = standard_pn if passengers is None else int(passengers)
    max_payload = float(core_vehicle.max_payload_kg)
    payload = max_payload * pf + _weighting.PASSENGER_MASS_KG * pn
    overrides = []
    if payload_fraction is not None:
        overrides.append(f"payload fraction {pf:g} (standard {standard_pf:g})")
    if passengers is not None:
        overrides.append(f"{pn} passengers at {_weighting.PASSENGER_MASS_KG:g} kg (standard 0 beyond the payload)")
    file_pf, file_pn = float(v.get("payload_fraction", 0.5)), int(v.get("passengers", 0))
    return {
        "basis": "user override: " + "; ".join(overrides) if overrides else
                 "standard (paper section 2.4.1): half the maximum payload, passengers at 65 kg each",
        "standard": not overrides,
        "payload_fraction": pf, "passengers": pn, "passenger_mass_kg": _weighting.PASSENGER_MASS_KG,
        "max_payload_kg": max_payload, "payload_kg": payload, "curb_mass_kg": float(core_vehicle.curb_mass_kg),
        "test_mass_kg": float(core_vehicle.curb_mass_kg) + payload,
        "vehicle_file_loading": {"payload_fraction": file_pf, "passengers": file_pn,
                                 "replaced": (file_pf, file_pn) != (pf, pn)},
    }


def _check_phases(names: Sequence[str], where: str) -> None:
    missing = [p for p in _weighting.PHASES if p not in names]
    extra = [p for p in names if p not in _weighting.PHASES]
    if missing or extra or not names:
        found = ", ".join(names) if names else "none"
        what = (f"lacks the {' and '.join(missing)} phase{'s' if len(missing) > 1 else ''}" if missing else
                f"has phases other than urban, rural and motorway ({', '.join(extra)})")
        _core.raise_input_error("cycle.phase", f"{where} {what} (found: {found}); certification needs the three K-WHVC "
                                               "phases urban, rural and motorway: give them in the phase column or "
                                               "with phase boundaries (--phase-boundaries T1 T2)")


def certify(vehicle: Any = None, cycle: Any = None, *, factors: Any = None, payload_fraction: float | None = None,
            passengers: int | None = None, road_loads: Any = "measured",
            phase_boundaries_s: Sequence[float] | None = None, model: str = "paper",
            model_options: Mapping[str, Any] | None = None, record_steps: bool = True,
            real_road: bool = False,
            altitude_smoothing_m: float = _cycles.DEFAULT_ALTITUDE_SMOOTHING_M, strict: bool = False) -> Certificate:
    """Certifies `vehicle` on `cycle` (defaults: the embedded truck, the embedded demonstration
    cycle, which is NOT the regulatory K-WHVC trace).

    factors: None (Table 2 by the vehicle's type), "U:R:M", three numbers or a Table 2 name.
    payload_fraction/passengers: None for the standard loading (half the maximum payload, 0
    passengers beyond it), else the user's override, recorded as such.
    road_loads: "measured" (the file's CdA and RRC), "eq22", "eq23" or "eq22_eq23" (paper
    eq. 22/23, see hes.road_loads), recorded in the certificate.
    phase_boundaries_s: (t1, t2) sets urban [t0, t1), rural [t1, t2), motorway [t2, end].
    real_road: the cycle is a measured log (speed + altitude or grade); its altitude is smoothed
    over altitude_smoothing_m metres (hes.cycles.real_road_cycle) and the three phases become
    optional (without them the whole-trip figure is reported, unweighted).
    strict: raise hes.InputError when the run has warnings (Certificate.result.warnings lists them).
    """
    vehicle_dict, vehicle_record = _vehicle_source(vehicle)
    use22, use23 = _road_loads.terms(road_loads)
    vj = vehicle_dict.get("vehicle")
    if isinstance(vj, dict):
        for name, used, eq, needs in (("cda_m2", use23, "eq23", "vehicle.frontal_area_m2"),
                                      ("rolling_resistance_coefficient", use22, "eq22", "the vehicle mass")):
            if name not in vj and not used:
                _core.raise_input_error(f"vehicle.{name}", f"missing; certification can approximate it with road loads "
                                                           f"{eq} (paper eq. {eq[2:]}, from {needs}), an explicit option "
                                                           f"(--road-loads {eq} or eq22_eq23)")
    # Validate the file as given, approximated terms filled with placeholders, so every other
    # error is the core's own one-liner.
    probe = json.loads(json.dumps(vehicle_dict))
    if isinstance(probe.get("vehicle"), dict):
        if use22:
            probe["vehicle"].setdefault("rolling_resistance_coefficient", 0.007)
        if use23:
            probe["vehicle"].setdefault("cda_m2", 5.0)
    core_vehicle = _core.load_vehicle_json(json.dumps(probe))

    table2_set = None
    try:
        table2_set = _weighting.factor_set_for(core_vehicle.category, core_vehicle.max_payload_kg,
                                               core_vehicle.bus_service)
    except _weighting.WeightingError as e:
        if factors is None:
            _input_error(e)
    if factors is None:
        factor_set = table2_set
    else:
        try:
            factor_set = _weighting.user_factor_set(factors)
        except _weighting.WeightingError as e:
            _input_error(e)
    # The loading overrides' rule and message of every front end (hes::check_loading).
    _api._check_loading(payload_fraction, passengers)
    loading = _loading(vehicle_dict, core_vehicle, payload_fraction, passengers)

    road_record = {"option": road_loads if isinstance(road_loads, str) else "_".join(road_loads), "approximated": []}
    sim_vehicle: Any = vehicle if vehicle is not None else None
    if use22 or use23:
        sim_vehicle, road_record = _road_loads.approximate_with_record(
            vehicle_dict, road_loads, payload_fraction=loading["payload_fraction"], passengers=loading["passengers"])
    sim_core = _core.load_vehicle_json(json.dumps(sim_vehicle)) if isinstance(sim_vehicle, dict) else core_vehicle
    road_record["cda_m2"] = float(sim_core.cda_m2)
    road_record["rolling_resistance_coefficient"] = float(sim_core.rolling_resistance_coefficient)
    road_record["crosswind_correction"] = (sim_vehicle if isinstance(sim_vehicle, dict) else vehicle_dict).get(
        "vehicle", {}).get("crosswind_correction", "vecto_declaration")
    if isinstance(road_record["crosswind_correction"], dict):
        road_record["crosswind_correction"] = "table"
    if not road_record["approximated"]:
        road_record["basis"] = "measured (CdA and rolling-resistance coefficient from the vehicle file)"
    else:
        names = {"rolling_resistance": "rolling resistance by eq. 22", "air_drag": "air drag by eq. 23"}
        road_record["basis"] = "approximated on request: " + ", ".join(names[a] for a in road_record["approximated"])

    cycle_record = _cycle_record(cycle)
    sim_cycle: Any = cycle
    real_road_record = None
    if real_road:
        if cycle is None:
            _core.raise_input_error("cycle", "a real-road run needs the measured log as the cycle")
        sim_cycle = _cycles.real_road_cycle(cycle, altitude_smoothing_m=altitude_smoothing_m)
        real_road_record = sim_cycle.attrs["real_road"]
    if phase_boundaries_s is not None:
        frame = sim_cycle if real_road else _cycles.frame_of(cycle)
        sim_cycle = _cycles.with_phase_boundaries(frame, phase_boundaries_s)
    cycle_obj, _ = load_cycle(sim_cycle)
    names = list(cycle_obj.phase_names)
    where = "the cycle" + (f" {cycle_record['source']}" if cycle_record else "")
    weighted_run = True
    if real_road and not all(p in names for p in _weighting.PHASES):
        weighted_run = False
    else:
        _check_phases(names, where)

    result = simulate(sim_vehicle, sim_cycle, payload_fraction=loading["payload_fraction"],
                      passengers=loading["passengers"], record_steps=record_steps, model=model,
                      model_options=model_options, strict=strict)
    fuel = sim_core.fuel
    if weighted_run:
        for p in _weighting.PHASES:  # a phase without distance has no g/km to report or weight
            s = result.phases.get(p) or {}
            if not (s.get("distance_km") or 0) > 0:
                _core.raise_input_error(
                    "cycle.phase", f"the {p} phase of {where} covers no distance ({s.get('duration_s', 0):g} s, "
                                   f"{s.get('co2_g', 0):.2f} g CO2): its g/km, and so the weighted figure, is undefined; "
                                   f"certification needs each of the three phases to move")
        try:
            weighted = _weighting.weighted(result.phases, factor_set, fuel)
        except _weighting.WeightingError as e:
            _input_error(e)
    else:
        weighted = {"weights": None, "note": "real-road log without the three phases: whole-trip figures, not weighted"}
        for q in ("fuel_g_per_km", "fuel_kg_per_100km", "fuel_l_per_100km", "fuel_nm3_per_100km", "co2_g_per_km",
                  "fuel_economy_km_per_l", "fuel_economy_km_per_nm3"):
            weighted[q] = result.summary.get(q)
    phases = {}
    for p in _weighting.PHASES:
        if p in result.phases:
            s = result.phases[p]
            phases[p] = {k: s.get(k) for k in ("duration_s", "distance_km", "mean_speed_kmh", "fuel_g_per_km",
                                               "fuel_l_per_100km", "fuel_kg_per_100km", "fuel_nm3_per_100km",
                                               "co2_g_per_km", "co2_g")}
            phases[p]["weight"] = factor_set.weights()[p]
            phases[p]["reduced_speed_time_s"] = s.get("reduced_speed", {}).get("time_s")

    inputs = [vehicle_record, cycle_record or next(i for i in result.document["inputs"] if i["role"] == "cycle")]
    simulated_inputs = result.document["inputs"]
    is_demo = cycle is None
    document = {
        "format": CERTIFICATE_FORMAT, "format_version": CERTIFICATE_VERSION,
        "tool": result.document["tool"],
        "method": "HES paper (Seo & Park) sections 2.4.1 and 3.3: per-phase CO2 on the K-WHVC phases, weighted "
                  "with the Table 2 factors of the vehicle type",
        "inputs": inputs,
        "simulated_inputs": simulated_inputs,
        "cycle": {"source": inputs[1]["source"], "phase_names": names,
                  "phases_from": ("phase boundaries given by the user" if phase_boundaries_s is not None else
                                  "the cycle's phase column"),
                  "phase_boundaries_s": list(map(float, phase_boundaries_s)) if phase_boundaries_s is not None else None,
                  "synthetic_demonstration": is_demo,
                  "note": DEMO_CYCLE_NOTE if is_demo else None,
                  "real_road": real_road_record},
        "options": {"model": model, "model_options": {str(k): v for k, v in (model_options or {}).items()},
                    "road_loads": road_record["option"], "factors": None if factors is None else str(factors),
                    "payload_fraction": payload_fraction, "passengers": passengers,
                    "phase_boundaries_s": list(map(float, phase_boundaries_s)) if phase_boundaries_s is not None else None,
                    "real_road": bool(real_road), "altitude_smoothing_m": altitude_smoothing_m if real_road else None,
                    "record_steps": bool(record_steps)},
        "vehicle": {"name": core_vehicle.name, "category": core_vehicle.category, "bus_service": core_vehicle.bus_service,
                    "fuel": fuel, "max_payload_kg": float(core_vehicle.max_payload_kg)},
        "factor_set": factor_set.as_dict() | {"ratio": factor_set.ratio()},
        "table2_factor_set": None if table2_set is None else table2_set.as_dict() | {"ratio": table2_set.ratio()},
        "loading": loading,
        "road_loads": road_record,
        "phases": phases,
        "weighted": weighted,
        "whole_cycle": {k: result.summary.get(k) for k in ("distance_km", "duration_s", "co2_g_per_km", "fuel_g_per_km",
                                                          "fuel_l_per_100km")},
        "run": {"options": result.document["options"], "vehicle": result.document["vehicle"]},
        "warnings": result.warnings,
    }
    return Certificate(weighted=weighted, factor_set=factor_set, loading=loading, phases=phases, result=result,
                       document=document, vehicle_dict=sim_vehicle if isinstance(sim_vehicle, dict) else vehicle_dict,
                       cycle_frame=sim_cycle if real_road else None)


__all__ = ["Certificate", "certify", "DEMO_CYCLE_NOTE"]
