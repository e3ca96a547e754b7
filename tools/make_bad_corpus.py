"""Writes the malformed-input corpus of tests/data/bad/ (docs/robustness.md): each case is one
file that breaks one rule of the vehicle file (docs/vehicle-format.md) or the cycle file
(docs/cycle-format.md), built from tests/data/small_vehicle.json and a small valid cycle. The
file name is "<field>__<what>.<ext>" (the field the message must name). The expected exit codes
and messages are in tests/data/bad_cases.tsv, kept by hand: this tool only writes the inputs.

    python tools/make_bad_corpus.py
"""
from __future__ import annotations

import copy
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BAD = REPO / "tests" / "data" / "bad"
WARN = REPO / "tests" / "data" / "warn"
BASE = json.loads((REPO / "tests" / "data" / "small_vehicle.json").read_text())
CYCLE_HEAD = "time_s,speed_kmh\n"


def vehicle(edit) -> bytes:
    doc = copy.deepcopy(BASE)
    edit(doc)
    return (json.dumps(doc, indent=1) + "\n").encode()


def put(path: list, value):
    def edit(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return edit


def drop(path: list):
    def edit(doc):
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return edit


def cycle(rows: str, head: str = CYCLE_HEAD) -> bytes:
    return (head + rows).encode()


def both(*edits):
    def edit(doc):
        for e in edits:
            e(doc)
    return edit


VALID = vehicle(lambda d: None).decode()

CASES: dict[str, bytes] = {
    # Numbers outside the field's physical range (rule 6)
    "vehicle.curb_mass_kg__1e308.json": vehicle(put(["vehicle", "curb_mass_kg"], 1e308)),
    "vehicle.curb_mass_kg__too_light.json": vehicle(put(["vehicle", "curb_mass_kg"], 50)),
    "vehicle.max_payload_kg__above_range.json": vehicle(put(["vehicle", "max_payload_kg"], 1e7)),
    "vehicle.cda_m2__1e300.json": vehicle(put(["vehicle", "cda_m2"], 1e300)),
    "vehicle.rolling_resistance_coefficient__zero.json": vehicle(put(["vehicle", "rolling_resistance_coefficient"], 0)),
    "vehicle.tyre_dynamic_radius_m__five_metres.json": vehicle(put(["vehicle", "tyre_dynamic_radius_m"], 5)),
    "vehicle.wheels_inertia_kgm2__1e308.json": vehicle(put(["vehicle", "wheels_inertia_kgm2"], 1e308)),
    "vehicle.payload_fraction__above_one.json": vehicle(put(["vehicle", "payload_fraction"], 1.5)),
    "vehicle.passengers__fraction.json": vehicle(put(["vehicle", "passengers"], 2.5)),
    "vehicle.passengers__1e9.json": vehicle(put(["vehicle", "passengers"], 1e9)),
    "vehicle.crosswind_correction.factor__1e300.json": vehicle(
        put(["vehicle", "crosswind_correction"], {"speed_kmh": [0, 100], "factor": [1.0, 1e300]})),
    "vehicle.crosswind_correction__unknown_name.json": vehicle(put(["vehicle", "crosswind_correction"], "strong")),
    "vehicle.frontal_area_m2__tiny.json": vehicle(put(["vehicle", "frontal_area_m2"], 0.01)),
    "vehicle.bus_service__on_a_truck.json": vehicle(put(["vehicle", "bus_service"], "city")),
    "vehicle.axles__shares_not_one.json": vehicle(put(["vehicle", "axles"], [
        {"rrc_iso": 0.006, "fz_iso_n": 30000, "tyres": 2, "load_share": 0.5},
        {"rrc_iso": 0.006, "fz_iso_n": 30000, "tyres": 4, "load_share": 0.4}])),
    "vehicle.curb_mas__misspelt.json": vehicle(both(drop(["vehicle", "curb_mass_kg"]), put(["vehicle", "curb_mas"], 6000))),
    "engine.inertia_kgm2__1e308.json": vehicle(put(["engine", "inertia_kgm2"], 1e308)),
    "engine.idle_speed_rpm__5000.json": vehicle(put(["engine", "idle_speed_rpm"], 5000)),
    "engine.displacement_cm3__zero.json": vehicle(put(["engine", "displacement_cm3"], 0)),
    "engine.full_load_curve.full_load_torque_nm__1e9.json": vehicle(
        lambda d: d["engine"]["full_load_curve"]["full_load_torque_nm"].__setitem__(1, 1e9)),
    "engine.full_load_curve.drag_torque_nm__positive.json": vehicle(
        lambda d: d["engine"]["full_load_curve"]["drag_torque_nm"].__setitem__(0, 50)),
    "engine.fuel_map.fuel_g_per_h__negative.json": vehicle(lambda d: d["engine"]["fuel_map"]["fuel_g_per_h"].__setitem__(2, -1)),
    "engine.whtc_correction.urban__ten.json": vehicle(
        put(["engine", "whtc_correction"], {"urban": 10, "rural": 1, "motorway": 1})),
    "engine.fuel__a_number.json": vehicle(put(["engine", "fuel"], 1)),
    "engine.model_name__a_number.json": vehicle(put(["engine", "model_name"], 7)),
    "engine__missing.json": vehicle(drop(["engine"])),
    "gearbox.gears[0].ratio__1e6.json": vehicle(lambda d: d["gearbox"]["gears"][0].__setitem__("ratio", 1e6)),
    "gearbox.gears[0].efficiency__one_percent.json": vehicle(lambda d: d["gearbox"]["gears"][0].__setitem__("efficiency", 0.01)),
    "gearbox.gears__empty.json": vehicle(put(["gearbox", "gears"], [])),
    "gearbox.start_gear__beyond_the_box.json": vehicle(put(["gearbox", "start_gear"], 99)),
    "gearbox.torque_reserve__negative.json": vehicle(put(["gearbox", "torque_reserve"], -0.1)),
    "gearbox.shift_delay_s__an_hour.json": vehicle(put(["gearbox", "shift_delay_s"], 3600)),
    "gearbox.gears[1].downshift_threshold__above_upshift.json": vehicle(
        lambda d: d["gearbox"]["gears"][1].update(upshift_threshold=0.5, downshift_threshold=0.6)),
    "final_drive.ratio__1e6.json": vehicle(put(["final_drive", "ratio"], 1e6)),
    "final_drive__efficiency_and_loss_map.json": vehicle(put(["final_drive", "loss_map"], {
        "input_speed_rpm": [0, 0, 3000, 3000], "input_torque_nm": [-1e5, 1e5, -1e5, 1e5], "torque_loss_nm": [10, 10, 10, 10]})),
    "retarder.type__unknown.json": vehicle(put(["retarder"], {"type": "hydraulic"})),
    "retarder.ratio__1e9.json": vehicle(put(["retarder"], {"type": "gearbox_output", "ratio": 1e9,
                                                           "loss_curve": {"speed_rpm": [0, 3000], "loss_torque_nm": [1, 5]}})),
    "auxiliaries.power_w__1e12.json": vehicle(put(["auxiliaries"], {"power_w": 1e12})),
    # Free text of the wrong type or with control characters
    "name__a_number.json": vehicle(put(["name"], 42)),
    "description__nested_array.json": vehicle(put(["description"], [[1, 2], ["x"]])),
    "name__newline.json": vehicle(put(["name"], "two\nlines")),
    "source__a_number.json": vehicle(put(["source"], 3)),
    # Valid UTF-8 that breaks a line or reorders the text where it is shown (helper adv9's retry)
    "name__line_separator.json": vehicle(put(["name"], "two\u2028lines")),
    "name__c1_next_line.json": vehicle(put(["name"], "two\u0085lines")),
    "name__bidi_override.json": vehicle(put(["name"], "\u202etruck")),
    "description__paragraph_separator.json": vehicle(put(["description"], "one\u2029two")),
    # The file as a whole (rules 6 and 7)
    "vehicle file__duplicated_key.json": VALID.replace('"curb_mass_kg"', '"curb_mass_kg": 1, "curb_mass_kg"', 1).encode(),
    "vehicle file__number_beyond_a_double.json": VALID.replace('"curb_mass_kg": 6000', '"curb_mass_kg": 1e309', 1).encode(),
    "vehicle file__utf16.json": VALID.encode("utf-16"),
    "vehicle file__binary.json": bytes(range(256)) * 4,
    "vehicle file__latin1_name.json": VALID.replace('"small test truck"', '"caf\u00e9 truck"', 1).encode("latin-1"),
    "vehicle file__empty.json": b"",
    "vehicle file__an_array.json": b"[1, 2, 3]\n",
    "vehicle file__nested_too_deep.json": VALID.replace('"small test truck"', "[" * 100 + "]" * 100, 1).encode(),
    "format__other_tool.json": vehicle(put(["format"], "vecto-job")),
    # Cycles
    "cycle.speed_kmh__hexadecimal.csv": cycle("0,0\n1,0x1A\n2,10\n"),
    "cycle.speed_kmh__inf.csv": cycle("0,0\n1,inf\n2,10\n"),
    "cycle.speed_kmh__beyond_a_double.csv": cycle("0,0\n1,1e309\n2,10\n"),
    "cycle.speed_kmh__above_200.csv": cycle("0,0\n1,250\n2,10\n"),
    "cycle.speed_kmh__5000_digits.csv": cycle("0,0\n1," + "7" * 5000 + "\n2,10\n"),
    "cycle.speed_kmh__column_missing.csv": cycle("0,0\n1,10\n", head="time_s,grade_percent\n"),
    "cycle.speed_kmh__twice.csv": cycle("0,0,0\n1,10,10\n", head="time_s,speed_kmh,speed_kmh\n"),
    "cycle.time_s__1e300.csv": cycle("0,0\n1e300,10\n"),
    "cycle.time_s__negative.csv": cycle("-5,0\n1,10\n"),
    "cycle.time_s__step_of_a_tenth_microsecond.csv": cycle("0,0\n0.0000001,0\n1,10\n"),
    "cycle.time_s__gap_of_two_hours.csv": cycle("0,0\n7200,0\n7201,10\n"),
    "cycle.time_s__one_sample.csv": cycle("0,0\n"),
    "cycle.grade_percent__sixty.csv": cycle("0,0,0\n1,10,60\n2,10,0\n", head="time_s,speed_kmh,grade_percent\n"),
    "cycle.grade_percent__wrong_unit.csv": cycle("0,0,0\n1,10,1\n", head="time_s,speed_kmh,grad [deg]\n"),
    "cycle.altitude_m__above_any_road.csv": cycle("0,0,100\n1,10,20000\n", head="time_s,speed_kmh,altitude_m\n"),
    "cycle.altitude_m__and_grade.csv": cycle("0,0,0,100\n1,10,0,100\n", head="time_s,speed_kmh,grade_percent,altitude_m\n"),
    "cycle.gear__fraction.csv": cycle("0,0,1\n1,10,2.5\n", head="time_s,speed_kmh,gear\n"),
    "cycle.gear__beyond_the_gearbox.csv": cycle("0,0,1\n1,10,9\n2,10,9\n", head="time_s,speed_kmh,gear\n"),
    "cycle.phase__empty_label.csv": cycle("0,0,urban\n1,10,\n", head="time_s,speed_kmh,phase\n"),
    "cycle.phase__control_character.csv": cycle("0,0,ur\x01ban\n1,10,urban\n", head="time_s,speed_kmh,phase\n"),
    "cycle.phase__line_separator.csv": cycle("0,0,urban\u2028x\n1,10,urban\u2028x\n", head="time_s,speed_kmh,phase\n"),
    "cycle.phase__bidi_override.csv": cycle("0,0,\u202eurban\n1,10,\u202eurban\n", head="time_s,speed_kmh,phase\n"),
    "cycle.phase__c1_next_line.csv": cycle("0,0,ur\u0085ban\n1,10,urban\n", head="time_s,speed_kmh,phase\n"),
    "cycle.phase__label_of_200_bytes.csv": cycle("0,0," + "u" * 200 + "\n1,10,urban\n", head="time_s,speed_kmh,phase\n"),
    "cycle file__utf16.csv": "time_s,speed_kmh\n0,0\n1,10\n".encode("utf-16"),
    "cycle file__binary.csv": b"time_s,speed_kmh\n" + bytes(range(256)),
    "cycle file__latin1_phase.csv": "time_s,speed_kmh,phase\n0,0,f\u00fcr\n1,10,f\u00fcr\n".encode("latin-1"),
    "cycle__no_header.csv": b"# only a comment\n\n",
}

# Valid input that must give a warning (docs/robustness.md, rule 9): tests/data/warn/.
WARNINGS: dict[str, bytes] = {
    "cycle.gear__gear_1_at_80_kmh.csv": cycle("".join(f"{t},80,1\n" for t in range(0, 31)), head="time_s,speed_kmh,gear\n"),
    "cycle.speed_kmh__idle_only.csv": cycle("0,0\n300,0\n600,0\n"),
    "cycle.gear__neutral_while_accelerating.csv": cycle("".join(f"{t},{2 * t},0\n" for t in range(0, 31)),
                                                       head="time_s,speed_kmh,gear\n"),
    # Top gear from standstill to 5 km/h, then held there for 30 s: the engine would turn at about
    # 100 rpm, so the clutch slips at idle the whole time (found by adv9).
    "cycle.gear__top_gear_at_walking_pace.csv": cycle("0,0,6\n" + "".join(f"{t},5,6\n" for t in range(1, 32)),
                                                      head="time_s,speed_kmh,gear\n"),
    "cycle.altitude_m__noise.csv": cycle("".join(f"{t},50,{100 + (3 if t % 2 else 0)}\n" for t in range(0, 301)),
                                         head="time_s,speed_kmh,altitude_m\n"),
}


def main() -> None:
    BAD.mkdir(parents=True, exist_ok=True)
    WARN.mkdir(parents=True, exist_ok=True)
    for folder, cases in ((BAD, CASES), (WARN, WARNINGS)):
        for name, data in cases.items():
            (folder / name).write_bytes(data)
    print(f"wrote {len(CASES)} cases to {BAD.relative_to(REPO)}, {len(WARNINGS)} to {WARN.relative_to(REPO)}")


if __name__ == "__main__":
    main()
