"""Writes the seed corpus of the fuzz harnesses (fuzz/corpus/<harness>/): small valid and broken
inputs, all made here from the project's own test vehicle and simple cycles. Deterministic;
re-run after changing it:  python fuzz/make_corpus.py
The harnesses also take tests/data/bad/ (the project's bad-input files) as seeds (scripts/fuzz.sh)."""
from __future__ import annotations

import json
import pathlib
import struct

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent
SMALL = json.loads((REPO / "tests" / "data" / "small_vehicle.json").read_text())


def _write(harness: str, name: str, data: bytes | str) -> None:
    d = HERE / "corpus" / harness
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data.encode() if isinstance(data, str) else data)


def vehicles() -> None:
    compact = json.dumps(SMALL, separators=(",", ":"))
    _write("fuzz_vehicle_json", "valid_small", compact)
    bus = json.loads(compact)
    bus["vehicle"].update(category="bus", bus_service="city", passengers=20, frontal_area_m2=7.5)
    _write("fuzz_vehicle_json", "valid_bus", json.dumps(bus, separators=(",", ":")))
    axles = json.loads(compact)
    axles["retarder"] = {"type": "secondary", "ratio": 2.0, "loss_map": {"speed_rpm": [0, 3000], "torque_loss_nm": [10, 40]}}
    _write("fuzz_vehicle_json", "retarder", json.dumps(axles, separators=(",", ":")))
    _write("fuzz_vehicle_json", "truncated", compact[: len(compact) // 2])
    _write("fuzz_vehicle_json", "nan_literal", compact.replace('"curb_mass_kg":6000', '"curb_mass_kg":NaN'))
    _write("fuzz_vehicle_json", "huge_number", compact.replace('"curb_mass_kg":6000', '"curb_mass_kg":1e308'))
    _write("fuzz_vehicle_json", "string_for_number", compact.replace('"cda_m2":5.0', '"cda_m2":"5"'))
    _write("fuzz_vehicle_json", "array_for_object", compact.replace('"final_drive":{', '"final_drive":[{', 1))
    _write("fuzz_vehicle_json", "empty_gears", compact.replace(compact[compact.index('"gears":['):compact.index(']', compact.index('"gears":[')) + 1], '"gears":[]'))
    _write("fuzz_vehicle_json", "deep_nesting", "[" * 2000 + "]" * 2000)
    _write("fuzz_vehicle_json", "not_utf8", b"{\"name\":\"\xff\xfe\"}")
    _write("fuzz_vehicle_json", "empty", "")


def cycles() -> None:
    rows = ["time_s,speed_kmh,grade_percent,phase"] + [f"{t},{min(60, 3 * t)},{(t % 5) - 2},{'urban' if t < 20 else 'rural'}"
                                                       for t in range(40)]
    _write("fuzz_cycle_csv", "valid_grade_phase", "\n".join(rows) + "\n")
    alt = ["# comment line", "time_s,speed_kmh,altitude_m,gear"] + [f"{t},{min(40, 2 * t)},{0.1 * t:.1f},{min(3, t // 5)}"
                                                                    for t in range(30)]
    _write("fuzz_cycle_csv", "valid_altitude_gear", "\n".join(alt) + "\n")
    _write("fuzz_cycle_csv", "units_header", "\ufefftime [s],v [km/h],grad [%]\r\n0,0,0\r\n1,5.5,1e-1\r\n2,11,0\r\n")
    _write("fuzz_cycle_csv", "wrong_unit", "time [s],v [m/s]\n0,0\n1,1\n")
    _write("fuzz_cycle_csv", "not_increasing", "time_s,speed_kmh\n0,0\n1,3\n1,4\n")
    _write("fuzz_cycle_csv", "short_row", "time_s,speed_kmh,phase\n0,0,urban\n1,2\n")
    _write("fuzz_cycle_csv", "nan_inf", "time_s,speed_kmh,grade_percent\n0,nan,0\n1,inf,-inf\n2,1e999,0x1p3\n")
    _write("fuzz_cycle_csv", "trailing_comma", "time_s,speed_kmh,\n0,0,\n1,1,\n")
    _write("fuzz_cycle_csv", "empty", "")


def _compact(samples, mode=0, mods=()) -> bytes:
    out = bytes([len(mods)])
    for index, value in mods:
        out += struct.pack("<H", index) + (struct.pack("<d", value) if index & 0x8000 else bytes([value & 0xFF]) + bytes(7))
    out += bytes([mode])
    for dt, v, g, gear in samples:
        out += bytes([dt, v, g & 0xFF, gear])
    return out


def simulate_seeds() -> None:
    up = [(16, min(2 * k, 120), 0, 0) for k in range(40)] + [(16, max(0, 120 - 6 * k), 0, 0) for k in range(21)]
    _write("fuzz_simulate", "ramp_flat", _compact(up))
    _write("fuzz_simulate", "ramp_hilly", _compact([(s[0], s[1], (k % 17) * 4 - 32, 0) for k, s in enumerate(up)]))
    _write("fuzz_simulate", "ramp_gears", _compact([(s[0], s[1], 0, min(6, s[1] // 20)) for s in up], mode=4))
    _write("fuzz_simulate", "ramp_altitude_vecto", _compact([(s[0], s[1], k % 5, 0) for k, s in enumerate(up)], mode=2 | 8))
    _write("fuzz_simulate", "heavier_draggier", _compact(up, mods=((2, 64), (5, 100))))  # curb mass, cda scaled
    raw = bytes([1]) + struct.pack("<H", 0x8000 | 2) + struct.pack("<d", 1e6) + bytes([1])
    for k in range(30):
        raw += struct.pack("<4d", 1.0, min(3.0 * k, 80.0), 1.5, 0.0)
    _write("fuzz_simulate", "raw_doubles", raw)


def python_seeds() -> None:
    """fuzz/python/fuzz_loaders.py: a selector byte, then the file (native: 0 vehicle, 1 cycle;
    vecto: the index of the reader in its VECTO table)."""
    for i, harness in enumerate(("fuzz_vehicle_json", "fuzz_cycle_csv")):
        for p in sorted((HERE / "corpus" / harness).iterdir()):
            _write("py_native", f"{harness[5:]}_{p.name}", bytes([i]) + p.read_bytes())
    header = '{"Header":{"FileVersion":%d},"Body":%s}'
    vecto = {
        0: [("vveh", header % (7, '{"CurbWeight":7750,"Loading":0,"CdA":5.2,"AxleConfig":{"Axles":[]}}'))],
        1: [("veng", header % (5, '{"Displacement":7700,"IdlingSpeed":600,"Inertia":3.8,"FullLoadCurves":[]}'))],
        2: [("vgbx", header % (6, '{"Gears":[{"Ratio":3.24},{"Ratio":6.7,"LossMap":"g1.vtlm"}]}')),
            ("bad_json", '{"Header":{"FileVersion":6},"Body":{"Gears":[NaN]}}')],
        3: [("vfld", "engine speed [1/min],full load torque [Nm],motoring torque [Nm],PT1 [s]\n600,500,-40,0.6\n"
                     "1200,1200,-60,0.3\n2100,900,-100,0.2\n")],
        4: [("vmap", "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n600,-100,0\n600,500,2000\n"
                     "1200,-100,0\n1200,1000,9000\n"), ("negative", "n,T,fc\n600,0,-1\n600,1,1\n700,0,1\n700,1,1\n")],
        5: [("vtlm", "Input Speed [rpm],Input Torque [Nm],Torque Loss [Nm]\n0,-2000,40\n0,2000,40\n3000,-2000,60\n"
                     "3000,2000,60\n")],
        6: [("vrlm", "Retarder Speed [rpm],Loss Torque [Nm]\n0,10\n2500,30\n")],
        7: [("vacc", "v [km/h],acc [m/s^2],dec [m/s^2]\n0,1,-1\n60,0.5,-1\n120,0.2,-1\n"),
            ("latin1", b"v [km/h],acc [m/s\xb2],dec [m/s\xb2]\n0,1,-1\n90,0.3,-1\n")],
        8: [("vdri", "<s>,<v>,<grad>,<stop>\n0,0,0,2\n100,60,1.5,0\n2000,80,-0.5,0\n"),
            ("utf16", "\ufeff<s>,<v>,<grad>,<stop>\n0,0,0,0\n10,5,0,0\n".encode("utf-16-le"))],
        9: [("vsum", "Job [-],Cycle [-],Status,CO2 [g/km]\n1,LongHaul,Success,812.5\n2,LongHaul,-,\n")],
        10: [("vmod", "time [s],v_act [km/h],n_eng_avg [1/min]\n0.5,0,600\n1.5,2.1,-\n2.5,x,700\n")],
    }
    for i, entries in vecto.items():
        for name, text in entries:
            _write("py_vecto", f"{i}_{name}", bytes([i]) + (text.encode() if isinstance(text, str) else text))


if __name__ == "__main__":
    vehicles()
    cycles()
    simulate_seeds()
    python_seeds()
    for d in sorted((HERE / "corpus").iterdir()):
        print(d.name, len(list(d.iterdir())), "seeds")
