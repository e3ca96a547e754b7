#!/usr/bin/env python3
"""Build the illustrative demonstration fleet in vehicles/fleet/: one generic vehicle per Korean
HDV type of the paper's Table 4 (and a CNG city bus), for `hes fleet` on examples/fleet/.

Each vehicle is built by tools/make_default_vehicle.py's physical models (full-load curve from
a torque plateau and rated power, friction-MEP drag, Willans fuel map with an efficiency
island, linear gear and axle loss maps) with the class's own engine size, rated power, masses,
drag area, tyres, gearbox and axle. The speed shape of the engine (torque plateau, efficiency
island, governor) is scaled with its rated speed; the level constants (efficiencies, friction
MEP, loss fractions) are those of the default truck. The CNG engine is a stoichiometric
spark-ignition engine: fuel lower heating value 47.1 MJ/kg (Korean pipeline natural gas, ~95 %
methane) and an indicated efficiency 12 % below the diesel's (throttling, lower compression).

The numbers are typical of the class (paper Table 1 test vehicles: 3.9 l 170 PS trucks,
12.7 l 540 PS heavy trucks at 30 t, 11.7 l 290 PS CNG and 12.7 l 440 PS diesel buses at
13-14.5 t; Korean bus capacities); they are not certified products, and the fleet built from
them is a plausible one, not Korea's. docs/fleet.md shows what it gives against the paper.

    python3 tools/make_fleet_vehicles.py      # deterministic; rewrites vehicles/fleet/*.json
"""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "vehicles" / "fleet"

_spec = importlib.util.spec_from_file_location("make_default_vehicle", REPO / "tools" / "make_default_vehicle.py")

PS = 735.49875
CNG_LHV_J_PER_G = 47100.0
CNG_EFFICIENCY_FACTOR = 0.88

# name: (display name, description, overrides of make_default_vehicle's constants, file fields)
FLEET = {
    "light_medium_truck_3p9l": dict(
        name="Generic medium-duty rigid truck, 3.9 l 170 PS diesel",
        what="2.5-ton class 4x2 rigid truck (Table 1 case 1 class: 3.9 l, 170 PS, 4,950 kg test weight)",
        category="rigid_truck", fuel="diesel", displacement_l=3.9, power_ps=170, rated_rpm=2500, peak_torque_nm=608,
        idle_rpm=700, curb_kg=3700, payload_kg=2500, cda_m2=4.2, rrc=0.0075, tyre=(215, 0.75, 17.5), wheels=6,
        wheel_inertia_each=4.0, gears=(5.38, 3.03, 1.70, 1.00, 0.78), final_drive=4.30, aux_w=2800, axle_nm=6.0),
    "heavy_rigid_truck_11l": dict(
        name="Generic heavy-duty rigid truck, 11 l 440 PS diesel",
        what="6x4 cargo truck with 15 t payload (a 5-25 t payload heavy-duty truck of Table 4)",
        category="rigid_truck", fuel="diesel", displacement_l=11.0, power_ps=440, rated_rpm=1900, peak_torque_nm=2100,
        idle_rpm=600, curb_kg=11500, payload_kg=15000, cda_m2=6.2, rrc=0.0070, tyre=(315, 0.80, 22.5), wheels=10,
        wheel_inertia_each=12.0, gears=(14.94, 11.73, 9.04, 7.09, 5.54, 4.35, 3.44, 2.70, 2.08, 1.63, 1.27, 1.00),
        final_drive=3.70, aux_w=5200, axle_nm=30.0),
    "tractor_12p7l": dict(
        name="Generic tractor-semitrailer, 12.7 l 540 PS diesel",
        what="4x2 tractor with a 3-axle box semitrailer, 27 t payload (Table 1 cases 8-10 class: 12.7 l, 540 PS)",
        category="tractor", fuel="diesel", displacement_l=12.7, power_ps=540, rated_rpm=1900, peak_torque_nm=2600,
        idle_rpm=600, curb_kg=15000, payload_kg=27000, cda_m2=5.8, rrc=0.0062, tyre=(315, 0.70, 22.5), wheels=12,
        wheel_inertia_each=11.5, gears=(14.94, 11.73, 9.04, 7.09, 5.54, 4.35, 3.44, 2.70, 2.08, 1.63, 1.27, 1.00),
        final_drive=2.85, aux_w=5000, axle_nm=40.0),
    "city_bus_cng_11p7l": dict(
        name="Generic city bus, 11.7 l 290 PS CNG",
        what="12 m low-floor city bus, CNG (Table 1 case 5 class: 11.7 l, 290 PS, 13,500 kg), 60 passengers capacity",
        category="bus", bus_service="city", fuel="cng", displacement_l=11.7, power_ps=290, rated_rpm=2100,
        peak_torque_nm=1200, idle_rpm=600, curb_kg=11500, payload_kg=60 * 65.0, cda_m2=5.2, rrc=0.0075,
        tyre=(275, 0.70, 22.5), wheels=6, wheel_inertia_each=8.0, gears=(3.43, 2.01, 1.42, 1.00, 0.83, 0.59),
        final_drive=6.17, aux_w=6500, axle_nm=30.0),
    "city_bus_diesel_9p9l": dict(
        name="Generic city bus, 9.9 l 320 PS diesel",
        what="12 m city bus, diesel (Table 1 case 11 engine size), 60 passengers capacity",
        category="bus", bus_service="city", fuel="diesel", displacement_l=9.9, power_ps=320, rated_rpm=2100,
        peak_torque_nm=1400, idle_rpm=600, curb_kg=11000, payload_kg=60 * 65.0, cda_m2=5.2, rrc=0.0075,
        tyre=(275, 0.70, 22.5), wheels=6, wheel_inertia_each=8.0, gears=(3.43, 2.01, 1.42, 1.00, 0.83, 0.59),
        final_drive=6.17, aux_w=6500, axle_nm=30.0),
    "express_bus_12p7l": dict(
        name="Generic inter-city/express coach, 12.7 l 440 PS diesel",
        what="12 m high-deck coach (Table 1 cases 4, 12, 13 class: 12.7 l, 440 PS, 13,900-14,500 kg), 45 seats",
        category="bus", bus_service="express", fuel="diesel", displacement_l=12.7, power_ps=440, rated_rpm=1900,
        peak_torque_nm=2100, idle_rpm=600, curb_kg=13000, payload_kg=45 * 65.0, cda_m2=4.8, rrc=0.0065,
        tyre=(295, 0.80, 22.5), wheels=6, wheel_inertia_each=11.0,
        gears=(11.73, 9.04, 7.09, 5.54, 4.35, 3.44, 2.70, 2.08, 1.63, 1.27, 1.00, 0.78), final_drive=3.08,
        aux_w=7000, axle_nm=30.0),
    "ordinary_bus_medium_6p3l": dict(
        name="Generic medium-duty ordinary bus, 6.3 l 240 PS diesel",
        what="9 m midibus, 35 passengers capacity (a medium-duty ordinary bus of Table 4)",
        category="bus", bus_service="ordinary", fuel="diesel", displacement_l=6.3, power_ps=240, rated_rpm=2500,
        peak_torque_nm=950, idle_rpm=600, curb_kg=7200, payload_kg=35 * 65.0, cda_m2=4.6, rrc=0.0075,
        tyre=(245, 0.70, 19.5), wheels=6, wheel_inertia_each=5.5, gears=(6.60, 3.81, 2.28, 1.46, 1.00, 0.79),
        final_drive=4.10, aux_w=4500, axle_nm=10.0),
}


def build(spec: dict) -> dict:
    m = importlib.util.module_from_spec(_spec)
    _spec.loader.exec_module(m)  # a fresh copy of the default's models and constants
    rated = spec["rated_rpm"]
    k = rated / m.RATED_SPEED_RPM  # speed shape scaled with the rated speed
    m.DISPLACEMENT_CM3 = spec["displacement_l"] * 1000.0
    m.DISPLACEMENT_L = spec["displacement_l"]
    m.IDLE_SPEED_RPM = float(spec["idle_rpm"])
    m.RATED_POWER_W = spec["power_ps"] * PS
    m.RATED_SPEED_RPM = float(rated)
    m.PEAK_TORQUE_NM = float(spec["peak_torque_nm"])
    m.PEAK_TORQUE_FROM_RPM = round(m.PEAK_TORQUE_FROM_RPM * k, -1)
    m.PEAK_TORQUE_TO_RPM = round(m.PEAK_TORQUE_TO_RPM * k, -1)
    m.FULL_LOAD_AT_IDLE_NM = 0.56 * m.PEAK_TORQUE_NM
    m.MAX_SPEED_RPM = round(rated * 1.12, -2)
    m.ISLAND_SPEED_RPM = round(m.ISLAND_SPEED_RPM * k, -1)
    m.ENGINE_INERTIA_KGM2 = 1.3 + 0.41 + 0.27 * m.DISPLACEMENT_L
    m.FUEL_MAP_TORQUE_STEP_NM = 100.0 if m.PEAK_TORQUE_NM < 1500 else 200.0
    if spec["fuel"] == "cng":
        m.DIESEL_LHV_J_PER_G = CNG_LHV_J_PER_G
        m.PEAK_INDICATED_EFFICIENCY *= CNG_EFFICIENCY_FACTOR
    m.CURB_MASS_KG = float(spec["curb_kg"])
    m.MAX_PAYLOAD_KG = float(spec["payload_kg"])
    m.CDA_M2 = spec["cda_m2"]
    m.ROLLING_RESISTANCE_COEFFICIENT = spec["rrc"]
    w, aspect, rim = spec["tyre"]
    m.TYRE_FREE_RADIUS_M = (rim * 25.4 + 2.0 * aspect * w) / 2000.0
    m.TYRE_DYNAMIC_RADIUS_M = m.TYRE_FREE_RADIUS_M * 3.0 / math.pi
    m.WHEELS_INERTIA_KGM2 = spec["wheels"] * spec["wheel_inertia_each"]
    m.GEAR_RATIOS = tuple(spec["gears"])
    m.FINAL_DRIVE_RATIO = spec["final_drive"]
    m.AUX_POWER_W = spec["aux_w"]
    m.AXLE_LOSS_CONSTANT_NM = spec["axle_nm"]
    top = m.PEAK_TORQUE_NM * 1.15
    m.GEAR_MAP_SPEEDS_RPM = m.np.arange(0.0, m.MAX_SPEED_RPM + 200.1, 200.0)
    m.GEAR_MAP_TORQUES_NM = m.np.arange(-400.0, top + 200.0, 200.0)
    fd_top = max(spec["gears"]) * m.PEAK_TORQUE_NM * 1.1
    fd_speed = m.MAX_SPEED_RPM / min(spec["gears"]) * 1.1
    m.AXLE_MAP_SPEEDS_RPM = m.np.arange(0.0, fd_speed + 500.1, 500.0)
    m.AXLE_MAP_TORQUES_NM = m.np.linspace(-0.3 * fd_top, fd_top, 23)
    v = m.build_vehicle()
    m.check(v)
    v["name"] = spec["name"]
    v["description"] = (f"Generic, illustrative {spec['what']}, built by tools/make_fleet_vehicles.py from the "
                        f"physical models of tools/make_default_vehicle.py. Not a certified product; part of "
                        f"the demonstration fleet (docs/fleet.md).")
    v["vehicle"]["category"] = spec["category"]
    if "bus_service" in spec:
        v["vehicle"]["bus_service"] = spec["bus_service"]
    v["engine"]["fuel"] = spec["fuel"]
    if spec["fuel"] == "cng":  # no WHTC test of a CNG engine at hand: no correction
        v["engine"]["whtc_correction"] = {"urban": 1.0, "rural": 1.0, "motorway": 1.0}
    v["gearbox"]["skip_gears"] = len(spec["gears"]) > 7
    return v, m


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for key, spec in FLEET.items():
        vehicle, m = build(spec)
        path = OUT / f"{key}.json"
        path.write_text(m.to_json(vehicle) + "\n", encoding="utf-8")
        print(f"wrote {path.relative_to(REPO)} ({path.stat().st_size / 1000:.0f} kB)")


if __name__ == "__main__":
    main()
