"""Writes tests/data/: a small valid vehicle and the malformed-input corpus derived from it.

Each bad file is named <field>__<what>.<json|csv>; the tests of both command lines and of the
Python API expect exit code 2 (or hes.InputError) with a one-line message naming <field>.
Run: python tools/make_bad_inputs.py
"""
import copy
import json
import pathlib

DATA = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data"


def small_vehicle():
    speeds = [500, 1000, 1500, 2000, 2500]
    fuel_map = {"speed_rpm": [], "torque_nm": [], "fuel_g_per_h": []}
    for n in speeds:
        for t in (-120, 0, 1300):
            fuel_map["speed_rpm"].append(n)
            fuel_map["torque_nm"].append(t)
            # 200 g/kWh plus a speed term; no fuel on the drag curve.
            fuel_map["fuel_g_per_h"].append(0 if t < 0 else round(500 + 0.2 * n + 0.020944 * n * t, 3))
    return {
        "format": "hes-vehicle",
        "format_version": 1,
        "name": "small test truck",
        "description": "Small, hand-checkable test vehicle (efficiency gear stages, bilinear fuel map).",
        "vehicle": {"category": "rigid_truck", "curb_mass_kg": 6000, "max_payload_kg": 4000, "payload_fraction": 0.5,
                    "cda_m2": 5.0, "rolling_resistance_coefficient": 0.0075, "tyre_dynamic_radius_m": 0.45,
                    "wheels_inertia_kgm2": 30},
        "engine": {"fuel": "diesel", "displacement_cm3": 6000, "idle_speed_rpm": 600, "inertia_kgm2": 3.0,
                   "full_load_curve": {"speed_rpm": speeds, "full_load_torque_nm": [700, 1000, 1000, 900, 750],
                                       "drag_torque_nm": [-40, -55, -70, -90, -110]},
                   "fuel_map": fuel_map, "whtc_correction": {"urban": 1.0, "rural": 1.0, "motorway": 1.0}},
        "gearbox": {"gears": [{"ratio": r, "efficiency": 0.99 if r == 1.0 else 0.97}
                              for r in (6.6, 3.8, 2.3, 1.45, 1.0, 0.8)]},
        "final_drive": {"ratio": 4.0, "efficiency": 0.96},
        "retarder": {"type": "none"},
        "auxiliaries": {"power_w": 2500},
    }


def bad_vehicles(good):
    def mutated(fn):
        v = copy.deepcopy(good)
        fn(v)
        return v

    def uncovered_map(v):
        m = v["engine"]["fuel_map"]
        m["torque_nm"] = [min(t, 800) for t in m["torque_nm"]]

    def unsorted_curve(v):
        v["engine"]["full_load_curve"]["speed_rpm"][2] = 900

    return {
        "vehicle.curb_mass_kg__negative.json": mutated(lambda v: v["vehicle"].update(curb_mass_kg=-100)),
        "vehicle.category__van.json": mutated(lambda v: v["vehicle"].update(category="van")),
        "vehicle.tyre_dynamic_radius_m__missing.json": mutated(lambda v: v["vehicle"].pop("tyre_dynamic_radius_m")),
        "format_version__2.json": mutated(lambda v: v.update(format_version=2)),
        "engine.fuel__petrol.json": mutated(lambda v: v["engine"].update(fuel="petrol")),
        "engine.full_load_curve__speeds_not_increasing.json": mutated(unsorted_curve),
        "engine.fuel_map.torque_nm__below_full_load.json": mutated(uncovered_map),
        "gearbox.gears[2].ratio__not_decreasing.json": mutated(lambda v: v["gearbox"]["gears"][2].update(ratio=5.0)),
        "final_drive.efficiency__above_one.json": mutated(lambda v: v["final_drive"].update(efficiency=1.3)),
    }


BAD_CYCLES = {
    "cycle.time_s__not_increasing.csv": "time_s,speed_kmh\n0,0\n1,5\n1,6\n",
    "cycle.speed_kmh__negative.csv": "time_s,speed_kmh\n0,0\n1,-5\n",
    "cycle.speed_kmh__text.csv": "time_s,speed_kmh\n0,0\n1,fast\n",
    "cycle.grade_percent__nan.csv": "time_s,speed_kmh,grade_percent\n0,0,0\n1,5,nan\n",
    "cycle.altitude_m__implied_grade_too_steep.csv": "time_s,speed_kmh,altitude_m\n0,36,0\n1,36,9\n",
    "cycle__unknown_column.csv": "time_s,speed,grade_percent\n0,0,0\n1,5,0\n",
    "cycle__short_row.csv": "time_s,speed_kmh\n0,0\n1\n",
    "cycle.speed_kmh__wrong_unit.csv": "time [s],speed [m/s]\n0,0\n1,5\n",
}


def main():
    (DATA / "bad").mkdir(parents=True, exist_ok=True)
    good = small_vehicle()
    (DATA / "small_vehicle.json").write_text(json.dumps(good, indent=1) + "\n")
    for name, vehicle in bad_vehicles(good).items():
        (DATA / "bad" / name).write_text(json.dumps(vehicle, indent=1) + "\n")
    (DATA / "bad" / "vehicle file__not_json.json").write_text('{"format": "hes-vehicle", \n')
    for name, text in BAD_CYCLES.items():
        (DATA / "bad" / name).write_text(text)


if __name__ == "__main__":
    main()
