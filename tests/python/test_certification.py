"""hes.certify and `hes certify`: the Table 2 factor set of the vehicle type, the standard loading,
the weighted figure from the per-phase results, phases from a column or from boundaries, the
eq. 22/23 road loads (hand numbers for a 10 t truck at 80 km/h) and the certificate file."""
import hashlib
import json
import subprocess

import numpy as np
import pandas as pd
import pytest

import hes
from hes import road_loads


def default_dict():
    return json.loads(hes.default_vehicle_text())


def run(command, *args):
    return subprocess.run([command, *map(str, args)], capture_output=True, text=True, timeout=120)


def test_default_truck_weighted_by_hand():
    c = hes.certify(record_steps=False)
    # Payload capacity 5000 kg: Table 2 row "<= 5 t", 2:4:4.
    assert c.factor_set.name == "truck_up_to_5t" and c.factor_set.ratio() == "2:4:4"
    assert c.loading["standard"] and c.loading["payload_fraction"] == 0.5 and c.loading["test_mass_kg"] == 5800 + 2500
    e = {p: c.result.phases[p]["co2_g_per_km"] for p in ("urban", "rural", "motorway")}
    assert c.weighted["co2_g_per_km"] == pytest.approx((2 * e["urban"] + 4 * e["rural"] + 4 * e["motorway"]) / 10, rel=1e-12)
    litres = {p: c.result.phases[p]["fuel_l_per_100km"] for p in e}
    l100 = (2 * litres["urban"] + 4 * litres["rural"] + 4 * litres["motorway"]) / 10
    assert c.weighted["fuel_l_per_100km"] == pytest.approx(l100, rel=1e-12)
    assert c.weighted["fuel_economy_km_per_l"] == pytest.approx(100 / l100, rel=1e-12)
    # The weighted figure differs from the distance-weighted whole cycle (weights are not distances).
    assert abs(c.weighted["co2_g_per_km"] - c.result.summary["co2_g_per_km"]) > 1
    assert c.document["cycle"]["synthetic_demonstration"] is True


def test_standard_loading_replaces_the_files_and_overrides_are_shown():
    v = default_dict()
    v["vehicle"]["payload_fraction"] = 1.0
    c = hes.certify(v, record_steps=False)
    assert c.loading["payload_fraction"] == 0.5 and c.loading["vehicle_file_loading"]["replaced"]
    assert c.result.document["vehicle"]["mass_kg"] == 5800 + 2500
    u = hes.certify(v, payload_fraction=0.2, passengers=3, record_steps=False)
    assert not u.loading["standard"] and u.loading["basis"].startswith("user override")
    assert u.result.document["vehicle"]["mass_kg"] == 5800 + 1000 + 3 * 65


@pytest.mark.parametrize("service,name", [("city", "city_bus"), ("ordinary", "ordinary_bus"),
                                          ("inter_city", "ordinary_bus"), ("express", "ordinary_bus")])
def test_bus_factor_sets(service, name):
    v = default_dict()
    v["vehicle"].update(category="bus", bus_service=service, max_payload_kg=45 * 65.0)
    c = hes.certify(v, record_steps=False)
    assert c.factor_set.name == name
    w = {"city_bus": (9, 1, 0), "ordinary_bus": (1, 2, 7)}[name]
    e = [c.result.phases[p]["co2_g_per_km"] for p in ("urban", "rural", "motorway")]
    assert c.weighted["co2_g_per_km"] == pytest.approx(sum(a * b for a, b in zip(w, e)) / 10, rel=1e-12)
    assert service in c.factor_set.rule


def test_bus_without_service_is_an_input_error():
    v = default_dict()
    v["vehicle"]["category"] = "bus"
    with pytest.raises(hes.InputError) as e:
        hes.certify(v, record_steps=False)
    assert e.value.field == "vehicle.bus_service"


@pytest.mark.parametrize("payload,name", [(5000, "truck_up_to_5t"), (5001, "truck_5_to_25t"), (25000, "truck_5_to_25t"),
                                          (30000, "truck_over_25t")])
def test_truck_and_tractor_factor_sets_by_payload_capacity(payload, name):
    v = default_dict()
    v["vehicle"].update(category="tractor", max_payload_kg=float(payload), curb_mass_kg=8000.0)
    c = hes.certify(v, payload_fraction=0.1, record_steps=False)  # light load: the small engine keeps up
    assert c.factor_set.name == name


def test_user_factors_and_errors():
    c = hes.certify(factors="1:3:6", record_steps=False)
    assert c.factor_set.source == "user" and c.weighted["weights"]["motorway"] == pytest.approx(0.6)
    assert hes.certify(factors="city_bus", record_steps=False).factor_set.ratio() == "9:1:0"
    with pytest.raises(hes.InputError) as e:
        hes.certify(factors="1:2", record_steps=False)
    assert e.value.field == "factors"
    for kwargs, field in (({"payload_fraction": "half"}, "payload_fraction"), ({"payload_fraction": 1.5}, "payload_fraction"),
                          ({"passengers": 2.5}, "passengers"), ({"passengers": "many"}, "passengers"),
                          ({"vehicle": "/nonexistent/bus.json"}, "vehicle file"), ({"vehicle": "{broken"}, "vehicle file"),
                          ({"cycle": "/nonexistent/k-whvc.csv"}, "cycle file")):
        with pytest.raises(hes.InputError) as e:
            hes.certify(**kwargs)
        assert e.value.field == field, (kwargs, e.value.field)


def flat_cycle(seconds=1200, phases=None):
    t = np.arange(seconds + 1, dtype=float)
    v = 50 + 20 * np.sin(t / 60.0)
    v[:10] = np.linspace(0, v[10], 10)
    frame = pd.DataFrame({"time_s": t, "speed_kmh": v})
    if phases is not None:
        frame["phase"] = phases(t)
    return frame


def test_cycle_without_the_three_phases_is_an_error_for_certification_only():
    frame = flat_cycle()
    hes.simulate(cycle=frame, record_steps=False)  # fine for a plain run
    with pytest.raises(hes.InputError) as e:
        hes.certify(cycle=frame)
    assert e.value.field == "cycle.phase" and "urban" in e.value.reason
    two = flat_cycle(phases=lambda t: np.where(t < 600, "urban", "rural"))
    with pytest.raises(hes.InputError) as e:
        hes.certify(cycle=two)
    assert "motorway" in e.value.reason


def test_phase_boundaries():
    frame = flat_cycle()
    c = hes.certify(cycle=frame, phase_boundaries_s=(300, 700), record_steps=True)
    steps = c.result.steps
    assert (steps["phase"] == "urban").sum() == 300 and (steps["phase"] == "rural").sum() == 400
    assert (steps["phase"] == "motorway").sum() == 500
    assert c.document["cycle"]["phase_boundaries_s"] == [300.0, 700.0]
    # Boundaries override the demonstration cycle's own phase column.
    d = hes.certify(phase_boundaries_s=(100, 200), record_steps=False)
    assert d.result.phases["urban"]["duration_s"] == 100
    for bad in [(700, 300), (0, 100), (100, 5000), (1,)]:
        with pytest.raises(hes.InputError) as e:
            hes.certify(cycle=frame, phase_boundaries_s=bad)
        assert e.value.field == "phase_boundaries_s"


# --- eq. 22 and 23 -------------------------------------------------------------------------

def test_eq22_and_eq23_for_a_10_t_truck_at_80_kmh_by_hand():
    # eq. 22: (0.005125 x 10000 + 17.601) kgf x 9.81 = 68.851 x 9.81 N.
    assert road_loads.eq22_force_n(10000) == pytest.approx(68.851 * 9.81, rel=1e-12)
    assert road_loads.eq22_coefficient(10000) == pytest.approx(0.0068851, rel=1e-12)
    # eq. 23 read with v in km/h: (0.002625 x 7 - 0.0006299) x 80^2 kgf x 9.81 = 0.0177451 x 6400 x 9.81 N.
    assert road_loads.eq23_force_n(7, 80) == pytest.approx(0.0177451 * 6400 * 9.81, rel=1e-12)
    assert 1100 < road_loads.eq23_force_n(7, 80) < 1130
    # As printed (v in m/s, no g) it would be 8.8 N, which is why the reading matters.
    assert (0.002625 * 7 - 0.0006299) * (80 / 3.6) ** 2 < 10
    cda = road_loads.eq23_cda_m2(7)
    assert 0.5 * 1.188 * cda * (80 / 3.6) ** 2 == pytest.approx(road_loads.eq23_force_n(7, 80), rel=1e-12)
    # Plausible: Cd = CdA / A of a box-shaped truck (0.4..0.8); f_r of truck tyres (0.005..0.009).
    assert 0.4 < cda / 7 < 0.8 and 0.005 < road_loads.eq22_coefficient(10000) < 0.009


def test_eq22_eq23_forces_in_the_simulation_at_80_kmh():
    v = default_dict()
    v["vehicle"]["frontal_area_m2"] = 7.0
    del v["vehicle"]["cda_m2"], v["vehicle"]["rolling_resistance_coefficient"]
    t = np.arange(0, 121, dtype=float)
    frame = pd.DataFrame({"time_s": t, "speed_kmh": np.full(t.size, 80.0)})
    pf = (10000 - 5800) / 5000  # 10 t as simulated
    c = hes.certify(v, frame, road_loads="eq22_eq23", payload_fraction=pf, phase_boundaries_s=(40, 80))
    steps = c.result.steps
    speed = 80 / 3.6
    air = (steps["air_drag_kw"] * 1000 / speed).to_numpy()
    roll = (steps["rolling_resistance_kw"] * 1000 / speed).to_numpy()
    assert air[5:] == pytest.approx(0.0177451 * 6400 * 9.81, rel=1e-9)
    assert roll[5:] == pytest.approx(68.851 * 9.81, rel=1e-9)
    rl = c.document["road_loads"]
    assert rl["approximated"] == ["rolling_resistance", "air_drag"] and rl["crosswind_correction"] == "none"
    assert rl["rolling_resistance"]["mass_kg"] == pytest.approx(10000)


def test_missing_road_loads_need_the_explicit_option():
    v = default_dict()
    del v["vehicle"]["cda_m2"]
    with pytest.raises(hes.InputError) as e:
        hes.certify(v)
    assert e.value.field == "vehicle.cda_m2" and "eq23" in e.value.reason
    with pytest.raises(hes.InputError) as e:
        hes.certify(v, road_loads="eq23")
    assert e.value.field == "vehicle.frontal_area_m2"
    w = default_dict()
    del w["vehicle"]["rolling_resistance_coefficient"]
    with pytest.raises(hes.InputError) as e:
        hes.certify(w, road_loads="eq23")
    assert e.value.field == "vehicle.rolling_resistance_coefficient"
    c = hes.certify(w, road_loads="eq22", record_steps=False)
    assert c.document["road_loads"]["rolling_resistance"]["file_value"] is None
    assert c.document["road_loads"]["rolling_resistance_coefficient"] == pytest.approx(0.005125 + 17.601 / 8300)
    with pytest.raises(hes.InputError) as e:
        hes.certify(road_loads="eq24")
    assert e.value.field == "road_loads"


def test_approximate_returns_a_copy():
    v = default_dict()
    v["vehicle"]["frontal_area_m2"] = 6.0
    out = road_loads.approximate(v, "eq23")
    assert out["vehicle"]["cda_m2"] == pytest.approx(road_loads.eq23_cda_m2(6.0))
    assert v["vehicle"]["cda_m2"] == 5.0 and "crosswind_correction" not in v["vehicle"]
    assert road_loads.approximate(v, "measured") == v


# --- certificate and command ----------------------------------------------------------------

def test_certificate_file_records_inputs_and_results(tmp_path, repo):
    vehicle = repo / "tests" / "data" / "small_vehicle.json"
    cycle = repo / "cycles" / "hes_demo_3phase.csv"
    c = hes.certify(vehicle, cycle)
    paths = c.write(tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"certificate.json", "report.html", "summary.json", "steps.csv"}
    doc = json.loads((tmp_path / "certificate.json").read_text())
    assert doc["inputs"][0]["sha256"] == hashlib.sha256(vehicle.read_bytes()).hexdigest()
    assert doc["inputs"][1]["sha256"] == hashlib.sha256(cycle.read_bytes()).hexdigest()
    assert doc["tool"]["version"] == hes.__version__
    assert doc["factor_set"]["ratio"] == "2:4:4" and doc["loading"]["payload_kg"] == 2000
    assert doc["weighted"]["co2_g_per_km"] == c.weighted["co2_g_per_km"]
    assert doc["phases"]["urban"]["co2_g_per_km"] == c.result.phases["urban"]["co2_g_per_km"]
    assert doc["cycle"]["synthetic_demonstration"] is False  # a file was given, even if it is the same trace
    assert str(tmp_path / "certificate.json") in paths


def test_cng_economy_in_kg_and_nm3():
    v = default_dict()
    v["engine"]["fuel"] = "cng"
    c = hes.certify(v, record_steps=False)
    assert c.weighted["fuel_l_per_100km"] is None and c.weighted["fuel_economy_km_per_l"] is None
    assert c.weighted["fuel_nm3_per_100km"] == pytest.approx(c.weighted["fuel_kg_per_100km"] / 0.7168, rel=1e-9)
    text = c.text()
    assert "kg/100 km" in text and "Nm3/100 km" in text and "L/100 km" not in text


def test_hes_certify_command(hes_command, tmp_path):
    p = run(hes_command, "certify", "--out", tmp_path)
    assert p.returncode == 0, p.stderr
    c = hes.certify(record_steps=False)
    assert f"weighted CO2   {c.weighted['co2_g_per_km']:.2f} g/km" in p.stdout
    assert "NOT the regulatory K-WHVC trace" in p.stdout and "2:4:4" in p.stdout and "standard" in p.stdout
    doc = json.loads((tmp_path / "certificate.json").read_text())
    assert doc["weighted"]["co2_g_per_km"] == pytest.approx(c.weighted["co2_g_per_km"], rel=1e-15)


def test_hes_certify_errors_are_one_line(hes_command, tmp_path):
    flat = tmp_path / "flat.csv"
    flat_cycle().to_csv(flat, index=False)
    for args in (["--cycle", flat], ["--factors", "a:b:c"], ["--road-loads", "eq23"], ["--payload-fraction", "2"],
                 ["--cycle", flat, "--phase-boundaries", "900", "100"]):
        p = run(hes_command, "certify", *args)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        assert p.stderr.count("\n") == 1 and p.stderr.startswith("hes: error: "), p.stderr
    assert run(hes_command, "run", "--cycle", flat, "--quiet").returncode == 0
    p = run(hes_command, "certify", "--cycle", flat, "--phase-boundaries", "300", "700", "--quiet")
    assert p.returncode == 0, p.stderr


@pytest.mark.parametrize("name,ratio", [("city_bus_cng_11p7l", "9:1:0"), ("city_bus_diesel_9p9l", "9:1:0"),
                                        ("express_bus_12p7l", "1:2:7"), ("ordinary_bus_medium_6p3l", "1:2:7"),
                                        ("heavy_rigid_truck_11l", "1.5:3.5:5"), ("light_medium_truck_3p9l", "2:4:4"),
                                        ("tractor_12p7l", "1:3:6")])
def test_shipped_fleet_vehicles_get_their_table2_rows(repo, name, ratio):
    path = repo / "vehicles" / "fleet" / f"{name}.json"
    if not path.exists():
        pytest.skip(f"{path} not shipped on this branch")
    c = hes.certify(path, record_steps=False)
    assert c.factor_set.ratio() == ratio
    w = c.factor_set.weights()
    e = {p: c.result.phases[p]["co2_g_per_km"] for p in w}
    assert c.weighted["co2_g_per_km"] == pytest.approx(sum(w[p] * e[p] for p in w) / sum(w.values()), rel=1e-12)
    if c.document["vehicle"]["fuel"] == "cng":
        assert c.weighted["fuel_economy_km_per_nm3"] == pytest.approx(100 / c.weighted["fuel_nm3_per_100km"])
