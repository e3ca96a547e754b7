"""Road-load approximations of the HES paper (section 2.4.1, eq. 22 and 23) for vehicles whose
rolling-resistance coefficient or CdA is not known.

The paper takes both from the Japanese heavy-duty fuel-consumption method (The Energy
Conservation Center, 2005):

  eq. 22  F_R   = (0.005125 m + 17.601) g            m in kg, F_R in N
  eq. 23  F_air = (0.002625 A - 0.0006299) v^2        as printed: A in m2, "v in m/s"

Eq. 22 is consistent as printed (the bracket is a force in kgf; times g it is N): for 10 t it
gives 675.4 N, an equivalent coefficient of 0.00689. The simulator's rolling resistance is
f_r m g cos(alpha), so eq. 22 becomes the coefficient f_r = 0.005125 + 17.601 / m for the mass
as simulated (curb + payload + passengers), which gives eq. 22's force on a level road.

Eq. 23 as printed is not: with v in m/s a 7 m2 truck at 80 km/h would meet 0.0177 x 22.2^2 =
8.8 N of air drag, a hundred times too little. Read as the Japanese formula it comes from, the
bracket is in kgf per (km/h)^2 and v in km/h: 0.0177 x 80^2 = 113.6 kgf = 1114 N, i.e. CdA =
3.80 m2 (Cd 0.54 on 7 m2), a plausible truck. That is our reading. Since the formula is the whole
drag, the crosswind correction is off when eq. 23 is used, and
  CdA = 2 g (0.002625 A - 0.0006299) 3.6^2 / rho,   rho = 1.188 kg/m3 (the model's air density).

`approximate(vehicle_dict, which)` returns a copy of a native vehicle file (as a dict) with the
named terms replaced; `approximate_with_record` also returns what it did, for the certificate.
"""
from __future__ import annotations

import copy
import math
from typing import Any, Mapping

from . import _core
from .weighting import PASSENGER_MASS_KG

G = 9.81            # m/s2, as the core (vehicle.hpp kGravity)
AIR_DENSITY = 1.188  # kg/m3, as the core (vehicle.hpp kAirDensity, paper section 2.2.1)

CHOICES = ("measured", "eq22", "eq23", "eq22_eq23")


def eq22_force_n(mass_kg: float) -> float:
    """Rolling resistance of eq. 22 in N on a level road."""
    return (0.005125 * mass_kg + 17.601) * G


def eq22_coefficient(mass_kg: float) -> float:
    """The rolling-resistance coefficient equivalent to eq. 22 at `mass_kg`."""
    return 0.005125 + 17.601 / mass_kg


def eq23_force_n(frontal_area_m2: float, speed_kmh: float) -> float:
    """Air drag of eq. 23 in N, read with v in km/h and the bracket in kgf/(km/h)^2."""
    return (0.002625 * frontal_area_m2 - 0.0006299) * speed_kmh ** 2 * G


def eq23_cda_m2(frontal_area_m2: float) -> float:
    """The CdA (m2) whose drag 0.5 rho CdA v^2 equals eq. 23 at every speed."""
    return 2 * G * (0.002625 * frontal_area_m2 - 0.0006299) * 3.6 ** 2 / AIR_DENSITY


def terms(which: Any) -> tuple[bool, bool]:
    """(eq22, eq23) from "measured", "eq22", "eq23", "eq22_eq23" (or a sequence of eq22/eq23)."""
    if isinstance(which, str):
        if which not in CHOICES:
            _core.raise_input_error("road_loads", f"must be one of {', '.join(CHOICES)}, got \"{which}\"")
        return which in ("eq22", "eq22_eq23"), which in ("eq23", "eq22_eq23")
    items = list(which or [])
    for w in items:
        if w not in ("eq22", "eq23"):
            _core.raise_input_error("road_loads", f"items must be eq22 or eq23, got \"{w}\"")
    return "eq22" in items, "eq23" in items


def simulated_mass_kg(vehicle_dict: Mapping, payload_fraction: float | None = None,
                      passengers: int | None = None) -> float:
    """Curb + payload (+ 65 kg per passenger) of a vehicle dict at the given (or its own) loading."""
    v = vehicle_dict.get("vehicle", {})
    try:
        curb = float(v["curb_mass_kg"])
        max_payload = float(v.get("max_payload_kg", 0.0))
        pf = float(v.get("payload_fraction", 0.5)) if payload_fraction is None else float(payload_fraction)
        pn = int(v.get("passengers", 0)) if passengers is None else int(passengers)
    except (KeyError, TypeError, ValueError):
        _core.raise_input_error("vehicle.curb_mass_kg", "needed (a number) to approximate the rolling resistance (eq. 22)")
    return curb + max_payload * pf + PASSENGER_MASS_KG * pn


def approximate_with_record(vehicle_dict: Mapping, which: Any, *, payload_fraction: float | None = None,
                            passengers: int | None = None) -> tuple[dict, dict]:
    """The vehicle dict with the terms of `which` replaced, and a record of the values used.

    eq22 sets vehicle.rolling_resistance_coefficient to 0.005125 + 17.601 / m for the mass as
    simulated at the given loading (default: the file's), and drops vehicle.axles (eq. 22 is the
    whole rolling resistance). eq23 sets vehicle.cda_m2 from vehicle.frontal_area_m2 and turns
    the crosswind correction off (eq. 23 is the whole drag).
    """
    if not isinstance(vehicle_dict, Mapping) or not isinstance(vehicle_dict.get("vehicle"), Mapping):
        _core.raise_input_error("vehicle", "road-load approximation needs a native vehicle file (a dict with \"vehicle\")")
    use22, use23 = terms(which)
    out = copy.deepcopy(dict(vehicle_dict))
    v = out["vehicle"]
    record: dict = {"option": which if isinstance(which, str) else "_".join(w for w in ("eq22", "eq23") if w in which) or "measured",
                    "approximated": []}
    if use22:
        m = simulated_mass_kg(out, payload_fraction, passengers)
        if not m > 0:
            _core.raise_input_error("vehicle.curb_mass_kg", "must be positive to approximate the rolling resistance (eq. 22)")
        f_r = eq22_coefficient(m)
        record["approximated"].append("rolling_resistance")
        record["rolling_resistance"] = {
            "equation": "eq. 22: F_R = (0.005125 m + 17.601) g, m in kg",
            "mass_kg": m, "force_n": eq22_force_n(m), "rolling_resistance_coefficient": f_r,
            "file_value": v.get("rolling_resistance_coefficient"),
            "axles_dropped": "axles" in v}
        v["rolling_resistance_coefficient"] = f_r
        v.pop("axles", None)
    if use23:
        area = v.get("frontal_area_m2")
        if not isinstance(area, (int, float)) or isinstance(area, bool) or not math.isfinite(area) or area <= 0:
            _core.raise_input_error("vehicle.frontal_area_m2", "missing or not a positive number; the air-drag approximation "
                                                             "(eq. 23) needs the frontal area")
        cda = eq23_cda_m2(float(area))
        record["approximated"].append("air_drag")
        record["air_drag"] = {
            "equation": "eq. 23 read with v in km/h and the bracket in kgf/(km/h)^2: "
                        "F_air = (0.002625 A - 0.0006299) v^2 g",
            "frontal_area_m2": float(area), "cda_m2": cda, "force_at_80_kmh_n": eq23_force_n(float(area), 80.0),
            "air_density_kg_per_m3": AIR_DENSITY, "crosswind_correction": "none",
            "file_value": v.get("cda_m2"), "file_crosswind_correction": v.get("crosswind_correction", "vecto_declaration")}
        v["cda_m2"] = cda
        v["crosswind_correction"] = "none"
    return out, record


def approximate(vehicle_dict: Mapping, which: Any, **loading) -> dict:
    """`approximate_with_record` without the record (see there)."""
    return approximate_with_record(vehicle_dict, which, **loading)[0]
