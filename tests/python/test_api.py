"""hes.simulate: defaults, hand-checked physics, loading, cycles from Python data, bad input."""
import json
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
import pytest

import hes

G, RHO = 9.81, 1.188


def test_default_run_has_summary_phases_and_steps():
    r = hes.simulate()
    s = r.summary
    assert s["steps"] == 1800 and len(r.steps) == 1800
    assert list(r.phases) == ["urban", "rural", "motorway"]
    assert math.isclose(sum(p["distance_km"] for p in r.phases.values()), s["distance_km"], rel_tol=1e-12)
    assert math.isclose(sum(p["co2_g"] for p in r.phases.values()), s["co2_g"], rel_tol=1e-12)
    # Diesel carbon balance and eq. 20.
    assert math.isclose(s["co2_g"], 3.146 * s["fuel_g"], rel_tol=1e-12)
    assert math.isclose(s["fuel_economy_km_per_l"], 707 / (0.273 * s["co2_g_per_km"]), rel_tol=1e-12)
    assert math.isclose(s["fuel_l_per_100km"] * s["fuel_economy_km_per_l"], 100, rel_tol=1e-12)
    assert s["co2_g_per_tkm"] == pytest.approx(s["co2_g_per_km"] / 2.5)  # 50 % of 5 t payload
    for column in ("time_s", "target_speed_kmh", "speed_kmh", "acceleration_mps2", "grade_percent", "gear",
                   "engine_speed_rpm", "engine_torque_nm", "full_load_torque_nm", "air_drag_kw", "brake_kw",
                   "engine_kw", "fuel_rate_g_per_s", "co2_rate_g_per_s"):
        assert column in r.steps.columns
    assert r.steps["phase"].iloc[0] == "urban" and r.steps["phase"].iloc[-1] == "motorway"
    assert r.document["tool"]["version"] == hes.__version__


def test_energy_ledger_closes():
    r = hes.simulate()
    e = r.summary["energy_kwh"]
    terms = ["air_drag", "rolling_resistance", "grade", "acceleration", "wheel_inertia", "brake", "axle_loss",
             "retarder_loss", "gearbox_loss", "clutch_loss", "engine_inertia", "auxiliaries"]
    assert abs(e["engine"] - sum(e[t] for t in terms)) <= 1e-6 * e["engine_positive"]
    assert abs(e["ledger_residual"]) <= 1e-9 * e["engine_positive"]
    powers = r.steps[[t + "_kw" for t in terms]].sum(axis=1)
    np.testing.assert_allclose(powers, r.steps["engine_kw"], rtol=1e-9, atol=1e-9)
    # Integrating the per-step table gives the summary.
    kwh = (r.steps["engine_kw"] * r.steps["step_duration_s"]).sum() / 3600
    assert kwh == pytest.approx(e["engine"], rel=1e-12)


def test_constant_speed_flat_within_0p1_percent_of_hand_calculation(data_dir):
    """Small test vehicle at 60 km/h: road load, efficiencies, aux and the bilinear fuel map by hand."""
    spec = json.loads((data_dir / "small_vehicle.json").read_text())
    spec["vehicle"]["crosswind_correction"] = "none"  # k = 1 in eq. 3
    v = 60 / 3.6
    cycle = pd.DataFrame({"time_s": np.arange(0, 601.0), "speed_kmh": np.full(601, 60.0)})
    r = hes.simulate(spec, cycle)
    veh = spec["vehicle"]
    m = veh["curb_mass_kg"] + 0.5 * veh["max_payload_kg"]
    radius = veh["tyre_dynamic_radius_m"]
    force = veh["rolling_resistance_coefficient"] * m * G + 0.5 * RHO * veh["cda_m2"] * v * v
    gear = int(r.steps["gear"].iloc[-1])
    assert (r.steps["gear"] == gear).all(), "a steady cruise must not shift"
    gear_spec = spec["gearbox"]["gears"][gear - 1]
    fd = spec["final_drive"]
    w_engine = v / radius * fd["ratio"] * gear_spec["ratio"]
    t_engine = (force * radius / (fd["ratio"] * fd["efficiency"]) / (gear_spec["ratio"] * gear_spec["efficiency"])
                + spec["auxiliaries"]["power_w"] / w_engine)
    n_rpm = w_engine * 30 / math.pi
    fuel_g_per_h = 500 + 0.2 * n_rpm + 0.020944 * n_rpm * t_engine  # the map is exactly bilinear
    co2_by_hand = fuel_g_per_h / 3600 * 3.146 / (v / 1000)
    assert r.summary["co2_g_per_km"] == pytest.approx(co2_by_hand, rel=1e-3)
    assert r.summary["distance_km"] == pytest.approx(v * 600 / 1000, rel=1e-12)


def test_loading_overrides_and_passengers():
    full = hes.simulate(payload_fraction=1.0, record_steps=False)
    empty = hes.simulate(payload_fraction=0.0, record_steps=False)
    assert full.document["vehicle"]["mass_kg"] == 5800 + 5000
    assert empty.document["vehicle"]["mass_kg"] == 5800
    assert full.summary["co2_g_per_km"] > empty.summary["co2_g_per_km"]
    assert empty.summary["co2_g_per_tkm"] is None  # no payload: g/tkm undefined
    assert full.steps is None
    bus = hes.simulate(payload_fraction=0.0, passengers=20, record_steps=False)
    assert bus.document["vehicle"]["mass_kg"] == 5800 + 20 * 65


def test_dataframe_cycle_equals_the_csv_file(tmp_path):
    text = hes.default_cycle_text()
    path = tmp_path / "c.csv"
    path.write_text(text)
    frame = pd.read_csv(path, comment="#")
    a = hes.simulate(cycle=path)
    b = hes.simulate(cycle=frame)
    assert a.summary == b.summary
    assert a.document["inputs"][1]["sha256"] == hes._core.sha256_hex(text.encode())


def test_altitude_cycle_climbs():
    t = np.arange(0, 301.0)
    speed = np.minimum(t * 2, 50.0)
    flat = hes.simulate(cycle={"time_s": t, "speed_kmh": speed})
    climb = hes.simulate(cycle={"time_s": t, "speed_kmh": speed, "altitude_m": np.cumsum(speed / 3.6) * 0.03})
    assert climb.summary["energy_kwh"]["grade"] > 0
    assert climb.summary["co2_g_per_km"] > flat.summary["co2_g_per_km"]


def test_deterministic_and_thread_safe():
    first = hes.simulate(record_steps=False).summary
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda _: hes.simulate(record_steps=False).summary, range(6)))
    assert all(r == first for r in results)


def test_bad_files_raise_input_error_naming_the_field(data_dir):
    bad = sorted((data_dir / "bad").iterdir())
    assert len(bad) >= 10
    for path in bad:
        field = path.name.split("__")[0]
        kwargs = {"cycle": path} if path.suffix == ".csv" else {"vehicle": path}
        with pytest.raises(hes.InputError) as err:
            hes.simulate(**kwargs)
        assert err.value.field.startswith(field), (path.name, str(err.value))
        assert "\n" not in str(err.value)


@pytest.mark.parametrize("kwargs, field", [
    ({"vehicle": 42}, "vehicle"),
    ({"vehicle": "/nonexistent/truck.json"}, "vehicle file"),
    ({"vehicle": "{broken"}, "vehicle file"),
    ({"cycle": {"time_s": [0, 1]}}, "cycle.speed_kmh"),
    ({"cycle": {"time_s": [0, 1], "speed_kmh": ["a", "b"]}}, "cycle.speed_kmh"),
    ({"cycle": {"time_s": [0, 1, 2], "speed_kmh": [0, 1]}}, "cycle.speed_kmh"),
    ({"payload_fraction": 2.0}, "payload_fraction"),
    ({"passengers": -3}, "passengers"),
    ({"whtc_weights_outside_phases": (1, 1, 1)}, "whtc_weights"),
    ({"whtc_weights_outside_phases": (1, 1)}, "whtc_weights_outside_phases"),
])
def test_bad_arguments(kwargs, field):
    with pytest.raises(hes.InputError) as err:
        hes.simulate(**kwargs)
    assert err.value.field == field
    assert isinstance(err.value, ValueError)


def test_cng_vehicle_uses_its_carbon_factor_and_reports_gas_volume(data_dir):
    spec = json.loads((data_dir / "small_vehicle.json").read_text())
    spec["engine"]["fuel"] = "cng"
    s = hes.simulate(spec, record_steps=False).summary
    assert s["co2_g"] == pytest.approx(2.772 * s["fuel_g"], rel=1e-12)
    assert s["fuel_l_per_100km"] is None and s["fuel_economy_km_per_l"] is None
    # Methane at 0 degC, 101.325 kPa: 0.7168 kg/Nm3.
    assert s["fuel_nm3_per_100km"] == pytest.approx(s["fuel_g_per_km"] * 100 / 716.8, rel=1e-12)
    assert s["fuel_economy_km_per_nm3"] * s["fuel_nm3_per_100km"] == pytest.approx(100, rel=1e-12)


def test_whtc_weights_keyword_renamed():
    new = hes.simulate(whtc_weights_outside_phases=(0.2, 0.3, 0.5), record_steps=False)
    with pytest.warns(DeprecationWarning, match="whtc_weights_outside_phases"):
        old = hes.simulate(whtc_weights=(0.2, 0.3, 0.5), record_steps=False)
    assert new.summary == old.summary
    assert new.document["options"]["whtc_weights_without_phase"] == {"urban": 0.2, "rural": 0.3, "motorway": 0.5}


def test_prepare_whtc_keyword_renamed():
    new = hes.prepare(whtc_weights_outside_phases=(0.2, 0.3, 0.5)).simulate(record_steps=False)
    with pytest.warns(DeprecationWarning, match="whtc_weights_outside_phases"):
        old = hes.prepare(whtc_weights=(0.2, 0.3, 0.5)).simulate(record_steps=False)
    assert new.summary == old.summary
    with pytest.raises(hes.InputError) as e:
        hes.prepare(whtc_weights_outside_phases=(1, 1))
    assert e.value.field == "whtc_weights_outside_phases"


def test_a_dict_vehicle_names_where_a_bad_value_sits():
    # The bindings convert the dict without JSON text; their errors name the path to the value.
    import json as _json

    base = _json.loads(hes.api.default_vehicle_text())
    cases = [
        (("gearbox", "gears", 1, "loss_map", "input_speed_rpm", 3), object(), "gearbox.gears[1].loss_map.input_speed_rpm[3]",
         "cannot be a JSON value"),
        (("engine", "name_\udcff"), 1.0, "engine", "not valid Unicode"),
        (("description",), "bad \udcff text", "description", "not valid Unicode"),
    ]
    for where, value, field, reason in cases:
        d = _json.loads(_json.dumps(base))
        node = d
        for k in where[:-1]:
            node = node[k]
        node[where[-1]] = value
        with pytest.raises(hes.InputError) as e:
            hes.simulate(d)
        assert e.value.field == field and reason in e.value.reason, (e.value.field, e.value.reason)


def test_a_vehicle_file_changed_between_runs_is_read_anew(tmp_path):
    # Loaded vehicles are kept by the digest of the bytes read: an edit on disk must be seen.
    d = json.loads(hes.api.default_vehicle_text())
    path = tmp_path / "v.json"
    path.write_text(json.dumps(d))
    first = hes.simulate(path, record_steps=False)
    again = hes.simulate(path, record_steps=False)
    assert again.summary == first.summary
    d["vehicle"]["curb_mass_kg"] += 2000.0  # heavier: more fuel on the same cycle
    path.write_text(json.dumps(d))
    heavier = hes.simulate(path, record_steps=False)
    assert heavier.document["inputs"][0]["sha256"] != first.document["inputs"][0]["sha256"]
    assert heavier.summary["fuel_g"] > first.summary["fuel_g"]


def test_a_vehicle_dict_is_known_by_its_content():
    # A dict's digest is that of its content (SHA-256 of the document's CBOR form), not of the
    # object: key order does not change it, a changed value does, and a dict edited in place
    # between runs is loaded anew (the loaded vehicles are kept by that digest).
    d = json.loads(hes.api.default_vehicle_text())
    first = hes.simulate(d, record_steps=False)
    reordered = {k: d[k] for k in reversed(list(d))}
    assert hes.simulate(reordered, record_steps=False).document["inputs"][0] == first.document["inputs"][0]
    d["vehicle"]["curb_mass_kg"] += 2000.0
    heavier = hes.simulate(d, record_steps=False)
    assert heavier.document["inputs"][0]["sha256"] != first.document["inputs"][0]["sha256"]
    assert heavier.summary["fuel_g"] > first.summary["fuel_g"]
    d["vehicle"]["curb_mass_kg"] -= 2000.0  # back: the first content, digest and result again
    back = hes.simulate(d, record_steps=False)
    assert back.document == first.document


def test_a_vehicle_dict_seen_before_is_recognised_by_content_not_by_object():
    # hes.load_vehicle recognises a dict loaded before by comparing it with a snapshot (no digest
    # taken); whatever is edited in place, the digest it gives must be the digest of the dict's
    # content now (SHA-256 of its CBOR form, taken here afresh), and the vehicle the one loaded
    # from that content.
    d = json.loads(hes.api.default_vehicle_text())

    def digest_now():
        return hes._core.vehicle_dict_document(d)[1]

    def loaded_digest():
        return hes.api.load_vehicle(d)[1][2]

    first = loaded_digest()
    assert first == digest_now() and loaded_digest() == first and loaded_digest() == first  # the third: the snapshot's
    assert hes.api._DICT_SNAPSHOTS[id(d)][0] is not None
    fuel_map = d["engine"]["fuel_map"]["fuel_g_per_h"]
    edits = [
        lambda: fuel_map.__setitem__(100, fuel_map[100] * (1 + 2 ** -52)),  # one map point, the last bit
        lambda: d["gearbox"]["gears"][2].__setitem__("ratio", d["gearbox"]["gears"][2]["ratio"] + 0.5),  # deep in a list of dicts
        lambda: d["vehicle"].__setitem__("note", "added key"),
        lambda: d["vehicle"].pop("note"),  # the ratio's content again
        lambda: fuel_map.append(fuel_map.pop()),  # the same values in a changed list: the same digest
        lambda: d["vehicle"].__setitem__("curb_mass_kg", int(d["vehicle"]["curb_mass_kg"])),  # 8000.0 -> 8000: another CBOR
    ]
    seen = {first}
    for i, edit in enumerate(edits):
        edit()
        if "note" in d["vehicle"]:  # an unknown field: refused on every call, never taken from the snapshot
            for _ in range(2):
                with pytest.raises(hes.InputError) as e:
                    hes.api.load_vehicle(d)
                assert e.value.field == "vehicle.note"
            continue
        for _ in range(3):  # the second call takes a snapshot, the third and the next edit's first compare with it
            assert loaded_digest() == digest_now(), i
        seen.add(digest_now())
    assert len(seen) == 4 and loaded_digest() != first  # the map point, the ratio, the integer mass
    # A tuple is a JSON array like a list: the same content, the same digest.
    d["engine"]["fuel_map"]["fuel_g_per_h"] = tuple(fuel_map)
    assert loaded_digest() == digest_now() in seen
    assert loaded_digest() == digest_now() and hes.api._DICT_SNAPSHOTS[id(d)][0] is not None
    assert loaded_digest() == digest_now()
    # The comparison itself: floats bit for bit (-0.0 is not 0.0: another CBOR form), ints and
    # floats apart, bools apart from ints, keys in any order.
    same, snapshot = hes._core.same_vehicle_dict, hes._core.vehicle_dict_snapshot
    small = {"a": [0.0, 1, True, None, "x"], "b": {"c": (2.5,)}}
    assert same({"b": {"c": [2.5]}, "a": [0.0, 1, True, None, "x"]}, snapshot(small))
    for other in ({"a": [-0.0, 1, True, None, "x"], "b": {"c": (2.5,)}}, {"a": [0.0, 1.0, True, None, "x"], "b": {"c": (2.5,)}},
                  {"a": [0.0, 1, 1, None, "x"], "b": {"c": (2.5,)}}, {"a": [0.0, 1, True, None, "x"], "b": {"c": ()}},
                  {"a": [0.0, 1, True, None, "x"], "b": {"c": (2.5,), "d": 1}}):
        assert not same(other, snapshot(small)), other
        assert hes._core.vehicle_dict_document(other)[1] != hes._core.vehicle_dict_document(small)[1], other
    # A dict holding a type the snapshot does not take (a numpy array) is digested each call.
    import numpy as np

    d["engine"]["fuel_map"]["fuel_g_per_h"] = np.array(fuel_map)
    assert hes._core.vehicle_dict_snapshot(d) is None
    assert loaded_digest() == digest_now() == loaded_digest()
    d["engine"]["fuel_map"]["fuel_g_per_h"][100] += 1.0
    assert loaded_digest() == digest_now()


def test_input_digests_agree_between_the_python_and_cpp_front_ends(tmp_path):
    # hes.simulate takes an input's digest with hashlib, `hes run` (the C++ core) with its own
    # SHA-256 (FIPS 180-4 vectors in tests/cpp/test_run.cpp): the same file must get the same
    # digest. The vehicle file is padded with trailing blanks to lengths around the 64-byte block
    # and the 56-byte padding edge, where a SHA-256 implementation goes wrong if it does.
    import hashlib

    import hes.cli

    text = hes._core.default_vehicle_json().rstrip()
    for tail in (55, 56, 57, 63, 64, 65):
        data = text + b" " * ((tail - len(text)) % 64)
        path = tmp_path / f"v{tail}.json"
        path.write_bytes(data)
        out = tmp_path / f"out{tail}"
        assert hes.cli.main(["run", str(path), "--out", str(out), "--no-steps"]) == 0
        by_cpp = json.loads((out / "summary.json").read_text())["inputs"][0]["sha256"]
        by_python = hes.simulate(path, record_steps=False).document["inputs"][0]["sha256"]
        assert by_cpp == by_python == hashlib.sha256(data).hexdigest(), tail


def _counting_reads(monkeypatch):
    reads = []
    real = hes.api._read
    monkeypatch.setattr(hes.api, "_read", lambda p, role: reads.append(p) or real(p, role))
    return reads


def test_a_settled_vehicle_file_is_read_once_until_it_changes(tmp_path, monkeypatch):
    # The file's digest is kept with its state (inode, size, times) once its times are settled;
    # a write changes the times, even one that keeps the size, and the file is read anew.
    import time

    monkeypatch.setattr(hes.api, "_SETTLED_NS", -10**18)  # every file counts as settled: a test cannot wait 2 s
    reads = _counting_reads(monkeypatch)
    d = json.loads(hes.api.default_vehicle_text())
    path = tmp_path / "v.json"
    path.write_text(json.dumps(d))
    first = hes.simulate(path, record_steps=False)
    again = hes.simulate(path, record_steps=False)
    assert len(reads) == 1 and again.document == first.document
    time.sleep(0.05)  # past the file system clock's tick
    d["vehicle"]["curb_mass_kg"] += 2000.0  # 6000.0 -> 8000.0: the same length
    path.write_text(json.dumps(d))
    heavier = hes.simulate(path, record_steps=False)
    assert len(reads) == 2
    assert heavier.document["inputs"][0]["sha256"] != first.document["inputs"][0]["sha256"]
    assert heavier.summary["fuel_g"] > first.summary["fuel_g"]


def test_a_vehicle_file_written_just_now_is_read_on_every_run(tmp_path, monkeypatch):
    # A file changed within the last 2 s may change again within one clock tick without its times
    # moving (git's "racy" files): its digest is not kept, so each run reads and hashes it.
    reads = _counting_reads(monkeypatch)
    path = tmp_path / "v.json"
    path.write_text(hes.api.default_vehicle_text())
    hes.simulate(path, record_steps=False)
    hes.simulate(path, record_steps=False)
    assert len(reads) == 2


def test_a_fifo_without_a_writer_is_bad_input_not_a_hang(tmp_path):
    # Opened without blocking, as the C++ reader opens it: a named pipe no one writes reads as
    # empty (refused), a directory is refused by name; run in a child so a regression cannot hang the suite.
    import os
    import subprocess
    import sys

    fifo = tmp_path / "v.json"
    os.mkfifo(fifo)
    code = ("import sys, hes\n"
            "for kw in ({'vehicle': sys.argv[1]}, {'cycle': sys.argv[1]}, {'vehicle': sys.argv[2]}):\n"
            "    try:\n        hes.simulate(**kw)\n    except hes.InputError as e:\n        print(e.field)\n")
    p = subprocess.run([sys.executable, "-c", code, str(fifo), str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.stdout.split("\n")[:3] == ["vehicle file", "cycle", "vehicle file"], (p.stdout, p.stderr)
