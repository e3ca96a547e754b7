"""VECTO 3.0.1 declaration tables (python/hes/vecto/declaration.py) against the values of
docs/vecto-model-notes.md sections 2, 3.2, 3.5, 4.6 and 4.9 for VECTO's example vehicles."""
import pathlib

import pytest

import hes
from hes.vecto import declaration, files

REFERENCE = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "vecto"
JOBS = {"40t": "40t-long-haul-truck/40t_Long_Haul_Truck.vecto", "12t": "12t-delivery-truck/12t Delivery Truck.vecto"}


@pytest.fixture(scope="module")
def reference():
    if not REFERENCE.is_dir():
        pytest.skip(f"VECTO reference data not found at {REFERENCE} (third-party data, kept outside the repo)")
    return REFERENCE


@pytest.fixture(scope="module")
def tables(reference):
    return declaration.Declaration(reference / "declaration")


@pytest.fixture(scope="module")
def jobs(reference):
    return {name: files.read_job(reference / path) for name, path in JOBS.items()}


def segment_of(tables, job):
    vehicle = job.vehicle
    return tables.segment(vehicle["VehCat"], vehicle["AxleConfig"]["Type"], vehicle["MassMax"])


def input_error(call, *args):
    with pytest.raises(hes.InputError) as caught:
        call(*args)
    return caught.value


def test_segments_of_the_examples(tables, jobs):
    tractor = segment_of(tables, jobs["40t"])
    assert tractor.hdv_class == 5 and tractor.vacc_file == "Truck.vacc"
    assert [m.name for m in tractor.missions] == ["LongHaul", "RegionalDelivery"]
    long_haul, regional = tractor.missions
    assert (long_haul.extra_mass_kg, regional.extra_mass_kg) == (7500, 7500)
    assert (long_haul.reference_payload, regional.reference_payload) == (19300, 12900)
    assert long_haul.truck_axle_shares == (0.20, 0.25) and long_haul.trailer == (0.55, 3)
    assert regional.truck_axle_shares == (0.25, 0.25) and regional.trailer == (0.50, 3)
    assert long_haul.crosswind_set == "TractorSemitrailer"
    assert long_haul.cycle_path.name == "LongHaul.vdri" and long_haul.cycle_path.is_file()

    rigid = segment_of(tables, jobs["12t"])
    assert rigid.hdv_class == 2
    assert [m.name for m in rigid.missions] == ["LongHaul", "RegionalDelivery", "UrbanDelivery"]
    assert all(m.extra_mass_kg == 1900 and m.reference_payload == "f" and m.trailer is None for m in rigid.missions)
    assert rigid.mission("LongHaul").truck_axle_shares == (0.4, 0.6)
    assert rigid.mission("UrbanDelivery").truck_axle_shares == (0.45, 0.55)
    assert rigid.mission("UrbanDelivery").crosswind_set == "RigidSolo"


def test_segment_selection_rule(tables):
    # first valid row with GVW_min <= GVW < GVW_max (notes 2.1)
    assert tables.segment("RigidTruck", "4x2", 7.5).hdv_class == 1
    assert tables.segment("RigidTruck", "4x2", 10.0).hdv_class == 2
    assert tables.segment("RigidTruck", "4x2", 12.0).hdv_class == 3
    assert tables.segment("RigidTruck", "4x2", 16.0).hdv_class == 4
    assert tables.segment("RigidTruck", "6x2", 26.0).hdv_class == 9
    assert tables.segment("Tractor", "6x2", 40.0).hdv_class == 10
    class4 = tables.segment("RigidTruck", "4x2", 18.0)
    assert [m.name for m in class4.missions] == ["LongHaul", "RegionalDelivery", "MunicipalUtility"]
    assert class4.mission("LongHaul").trailer == (0.5, 2) and class4.mission("MunicipalUtility").trailer is None
    for combo in (("RigidTruck", "4x2", 5.0),  # class 0 row is invalid
                  ("RigidTruck", "4x4", 12.0), ("CityBus", "4x2", 15.0),  # invalid in 3.0.1
                  ("Tractor", "4x2", 12.0), ("Truck", "4x2", 40.0)):
        assert input_error(tables.segment, *combo).field == "SegmentTable.csv"
    assert input_error(tables.segment, "Tractor", "4x2", float("nan")).field == "vehicle: MassMax"
    assert input_error(tables.segment("Tractor", "4x2", 40).mission, "UrbanDelivery").field == "mission"


def test_loadings(tables, jobs):
    tractor = segment_of(tables, jobs["40t"])
    for mission, reference in zip(tractor.missions, (19300, 12900)):
        assert mission.loadings(7100, 40000) == {"empty": 0.0, "reference": reference, "full": 25400}
    rigid = segment_of(tables, jobs["12t"])
    long_haul = rigid.mission("LongHaul").loadings(5850, 11900)
    assert long_haul["reference"] == pytest.approx(4487.78, abs=1e-6)  # 3.0.1: not capped (notes 2.1)
    assert long_haul["full"] == pytest.approx(4150, abs=1e-9)
    assert rigid.mission("LongHaul").loadings(5850, 11900, cap_reference_at_full=True)["reference"] == pytest.approx(4150)
    for name in ("RegionalDelivery", "UrbanDelivery"):
        assert rigid.mission(name).loadings(5850, 11900)["reference"] == pytest.approx(2983.89, abs=1e-6)
    assert input_error(rigid.mission("LongHaul").loadings, 11000, 11900).field == "vehicle: CurbWeight"


def rrc_of(tables, job, mission_name, axles=None):
    mission = segment_of(tables, job).mission(mission_name)
    base = job.vehicle["CurbWeight"] + mission.extra_mass_kg
    loads = mission.loadings(job.vehicle["CurbWeight"], job.vehicle["MassMax"] * 1000)
    axles = axles or job.vehicle["AxleConfig"]["Axles"]
    return [declaration.rolling_resistance(axles, mission.truck_axle_shares, mission.trailer, base + loads[k])
            for k in ("empty", "reference", "full")]


def test_rolling_resistance_table_of_notes_3_2(tables, jobs):
    assert rrc_of(tables, jobs["40t"], "LongHaul") == pytest.approx([0.006421, 0.005903, 0.005806], abs=1e-6)
    assert rrc_of(tables, jobs["40t"], "RegionalDelivery") == pytest.approx([0.006407, 0.006014, 0.005793], abs=1e-6)
    generic = [dict(axle, RRCISO=rrc) for axle, rrc in zip(jobs["40t"].vehicle["AxleConfig"]["Axles"], (0.00555, 0.00628))]
    assert rrc_of(tables, jobs["40t"], "LongHaul", generic) == pytest.approx([0.006370, 0.005855, 0.005759], abs=1e-6)
    assert rrc_of(tables, jobs["40t"], "RegionalDelivery", generic) == pytest.approx([0.006358, 0.005968, 0.005749], abs=1e-6)
    for mission in ("RegionalDelivery", "UrbanDelivery"):
        assert rrc_of(tables, jobs["12t"], mission) == pytest.approx([0.009389, 0.009088, 0.008995], abs=1e-6)
    long_haul = rrc_of(tables, jobs["12t"], "LongHaul")  # 7750 / (uncapped reference) / 11900 kg
    assert [long_haul[0], long_haul[2]] == pytest.approx([0.009457, 0.009060], abs=1e-6)
    axles = jobs["12t"].vehicle["AxleConfig"]["Axles"]
    assert input_error(declaration.rolling_resistance, axles, (0.2, 0.3, 0.5), None, 10000).field == "vehicle: AxleConfig.Axles"


def test_wheels(tables, jobs):
    for name, rdyn_mm, reduced_kg in (("40t", 488.27, 858), ("12t", 406.93, 217)):
        job = jobs[name]
        axles = job.vehicle["AxleConfig"]["Axles"]
        rdyn = tables.dynamic_radius_m(axles[1]["Wheels"], job.vehicle["Rim"])  # powered axle index 1
        assert rdyn * 1000 == pytest.approx(rdyn_mm, abs=0.01)
        assert rdyn * 1000 == pytest.approx(job.vehicle["rdyn"], abs=0.01)  # the file holds the declaration value
        trailer_axles = segment_of(tables, job).missions[0].trailer_axle_count
        assert tables.reduced_mass_kg(axles, rdyn, trailer_axles) == pytest.approx(reduced_kg, abs=1)
    assert tables.wheel_inertia_kgm2("315/70 R22.5") == 14.9
    assert tables.wheel_inertia_kgm2("385/65 R 22.5") == 19.2  # the trailer tyre as DeclarationData spells it
    assert tables.dynamic_radius_m("385/55 R22.5", "15° DC Rims") == pytest.approx(0.995 * 3.03 / (2 * 3.141592653589793))
    assert input_error(tables.dynamic_radius_m, "999/10 R1", "5° DC Rims").field == "vehicle: Wheels"
    assert input_error(tables.dynamic_radius_m, "315/70 R22.5", "steel").field == "vehicle: Rim"


def test_aux_power_of_the_examples(tables, jobs):
    expected = {("40t", "LongHaul"): (1000, 432, 350, 1771.4, 1340, 4893.4),
                ("40t", "RegionalDelivery"): (1200, 378, 200, 1507.1, 1820, 5105.1),
                ("12t", "LongHaul"): (939, 222, 200, 1771.4, 1180, 4312.4),
                ("12t", "RegionalDelivery"): (994, 192, 200, 1507.1, 1280, 4173.1),
                ("12t", "UrbanDelivery"): (883, 186, 150, 1391.4, 1320, 3930.4)}
    for (name, mission), values in expected.items():
        segment = segment_of(tables, jobs[name])
        technologies = declaration.aux_technologies(jobs[name].job)
        power = tables.aux_power_w(segment.hdv_class, segment.mission(mission), technologies)
        assert [power[k] for k in ("FAN", "STP", "AC", "ES", "PS", "total")] == pytest.approx(values, abs=0.05)


def test_aux_defaults_and_errors(tables):
    default = tables.aux_power_w(5, "LongHaul", {})
    assert default["FAN"] == 618 and default["STP"] == 720  # first rows: electronic visco, fixed displacement
    assert tables.aux_power_w(5, "LongHaul", {"ES": ["LED lights"]})["ES"] == pytest.approx(1190 / 0.7)
    assert input_error(tables.aux_power_w, 5, "LongHaul", {"FAN": "Jet engine"}).field == "Aux FAN"
    assert input_error(tables.aux_power_w, 5, "LongHaul", {"XX": ""}).field == "Aux"
    assert input_error(tables.aux_power_w, 5, "LongHaul", {"ES": ["Solar roof"]}).field == "Aux ES"
    assert input_error(tables.aux_power_w, 42, "LongHaul", {}).field == "VAUX/SP-Table.csv"


def test_whtc_vacc_pt1(tables):
    assert tables.whtc_weights("LongHaul") == (0.11, 0.0, 0.89)
    assert tables.whtc_weights("RegionalDelivery") == (0.17, 0.3, 0.53)
    assert tables.whtc_weights("UrbanDelivery") == (0.69, 0.27, 0.04)
    assert tables.acceleration_limits()["acc_mps2"] == [1, 1, 0.642857143, 0.5, 0.5]
    pt1 = tables.pt1()
    assert pt1["speed_rpm"] == [400, 800, 1000, 1200, 1400, 1500, 1750, 1800, 2000, 2500]
    assert pt1["pt1_s"] == [0, 0.47, 0.58, 0.53, 0.46, 0.43, 0.22, 0.2, 0.11, 0.11]


def test_missing_declaration_files(tmp_path):
    assert input_error(declaration.Declaration, tmp_path / "nowhere").reason == "declaration folder not found"
    assert input_error(declaration.Declaration, tmp_path).field == "SegmentTable.csv"
