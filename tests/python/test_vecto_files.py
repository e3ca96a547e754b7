"""Readers of VECTO files (python/hes/vecto/files.py), against VECTO's own example files
(read from ../shared/reference/vecto, never copied) and small hand-written files."""
import json
import math
import pathlib

import pytest

import hes
from hes.vecto import files

REFERENCE = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "vecto"


@pytest.fixture(scope="module")
def reference():
    if not REFERENCE.is_dir():
        pytest.skip(f"VECTO reference data not found at {REFERENCE} (third-party data, kept outside the repo)")
    return REFERENCE


def input_error(call, *args):
    with pytest.raises(hes.InputError) as caught:
        call(*args)
    return caught.value


# ------------------------------------------------------------------ the two example jobs

def test_40t_job(reference):
    job = files.read_job(reference / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto")
    assert job.gear_count == 12
    assert job.gear_ratios == [14.93, 11.64, 9.02, 7.04, 5.64, 4.4, 3.39, 2.65, 2.05, 1.6, 1.28, 1.0]
    assert job.axle_ratio == 2.59
    assert len(job.fuel_map["speed_rpm"]) == 112
    assert job.engine["IdlingSpeed"] == 560
    assert job.full_load["speed_rpm"][0] == 560 and job.full_load["speed_rpm"][-1] == 2100
    assert max(job.full_load["full_load_torque_nm"]) == 2300
    assert len(job.full_load["pt1_s"]) == 10
    assert job.retarder is None  # the TestData 40t has Retarder None (notes 4.4)
    assert job.vehicle["CurbWeight"] == 7100 and job.vehicle["AxleConfig"]["Type"] == "4x2"
    assert job.files["axle loss map"].name == "Axle 40t Truck.vtlm"
    assert [p.name for p in job.files.values()].count("Indirect Gear.vtlm") == 11
    assert job.files["gear 12 loss map"].name == "Direct Gear.vtlm"
    assert job.gear_full_loads == [None] * 12
    axle = job.axle_loss_map  # exactly 40 + 0.015 |T_in| (notes 1.8)
    assert all(math.isclose(loss, 40 + 0.015 * abs(t), abs_tol=1e-9)
               for t, loss in zip(axle["input_torque_nm"], axle["torque_loss_nm"]))
    assert len(set(job.all_files())) == len(job.all_files()) == 9


def test_12t_job(reference):
    job = files.read_job(reference / "12t-delivery-truck" / "12t Delivery Truck.vecto")
    assert job.gear_count == 6
    assert job.gear_ratios == [6.75, 3.6, 2.13, 1.39, 1.0, 0.78]
    assert job.axle_ratio == 4.0
    assert len(job.fuel_map["speed_rpm"]) == 185
    assert job.engine["IdlingSpeed"] == 600
    assert job.full_load["speed_rpm"][-1] == 2700  # last line has no newline
    assert job.retarder is None  # no Retarder.Type at all in this file
    assert job.files["gear 5 loss map"].name == "Direct Gear.vtlm"
    # Axle.vtlm: 4-column header over 3-value rows; gear maps: trailing commas (Eff ignored)
    assert len(job.axle_loss_map["torque_loss_nm"]) == 153
    assert set(job.gear_loss_maps[0]) == {"input_speed_rpm", "input_torque_nm", "torque_loss_nm"}


def test_cycles_and_limits(reference):
    cycle = files.read_vdri(reference / "declaration" / "MissionCycles" / "LongHaul.vdri")
    assert list(cycle) == ["s", "v", "grad", "stop"]
    assert cycle["s"][-1] == 108191 and cycle["v"][0] == 0 and cycle["stop"][0] == 2
    vacc = files.read_vacc(reference / "declaration" / "VACC" / "Truck.vacc")  # ANSI header "m/s²"
    assert vacc == {"speed_kmh": [0, 25, 50, 60, 120], "acc_mps2": [1, 1, 0.642857143, 0.5, 0.5],
                    "dec_mps2": [-1, -1, -1, -0.5, -0.5]}


def test_vsum_both_versions(reference):
    rows = files.read_vsum(reference / "40t-long-haul-truck" / "results-vecto-2.2" / "40t_Long_Haul_Truck.vsum")
    assert len(rows) == 6
    assert rows[1]["CO2 [g/km]"] == 973.4312 and rows[1]["Loading [kg]"] == 19300
    assert rows[0]["CO2 [g/tkm]"] == "-" and rows[0]["Cycle [-]"] == "Long_Haul.vdri"
    rows = files.read_vsum(reference / "40t-long-haul-truck" / "results-vecto-3.0.1" / "40t_Long_Haul_Truck.vsum")
    assert [r["Status"] for r in rows] == ["Success"] * 6
    assert rows[0]["Job [-]"] == "0-0" and rows[0]["CO2 [g/tkm]"] is None
    assert rows[4]["CO2 [g/km]"] == 956.4634 and rows[4]["∆altitude [m]"] == 0.1701


def test_vmod_both_versions(reference):
    folder = reference / "40t-long-haul-truck"
    v3 = files.read_vmod(folder / "results-vecto-3.0.1" / "40t_Long_Haul_Truck_LongHaulReferenceLoad.vmod")
    assert v3.columns[:3].tolist() == ["time [s]", "dt [s]", "dist [m]"]
    assert "Paux_FAN" in v3.columns and v3["Ploss Retarder [kW]"].isna().all()
    assert v3["dist [m]"].iloc[-1] == 108191
    v2 = files.read_vmod(folder / "results-vecto-2.2" / "40t_Long_Haul_Truck_Long_Haul_Reference Loading.vmod")
    assert len(v2) == 5283 and v2["FC-AUXc [g/h]"].isna().all()  # 2.2 writes "-"
    assert v2["FC-Map [g/h]"].sum() / 3600 / 108.1815 == pytest.approx(303.645, abs=1e-3)  # notes 9.3


# ------------------------------------------------------------------ small hand-written files

BOM = "\ufeff"


def write(path, text, bom=False):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text((BOM if bom else "") + text, encoding="utf-8")
    return path


def write_json(path, header_version, body):
    return write(path, json.dumps({"Header": {"FileVersion": header_version}, "Body": body}, indent=2), bom=True)


LOSS_MAP = "Input Speed [rpm],Input Torque [Nm],Torque Loss [Nm]\n0,-100,2\n0,100,2\n3000,-100,3\n3000,100,3\n"


def small_job(folder, job=None, engine=None, gearbox=None, vehicle=None):
    """A minimal declaration job; references use Windows separators and names with spaces."""
    axle = {"Wheels": "315/70 R22.5", "TwinTyres": False, "RRCISO": 0.006, "FzISO": 31300.0}
    write_json(folder / "truck.vveh", 7, {"VehCat": "Tractor", "CurbWeight": 7000.0, "MassMax": 40.0, "CdA": 6.0,
                                          "Rim": "5° DC Rims", "Retarder": {"Type": "None"},
                                          "AxleConfig": {"Type": "4x2", "Axles": [axle, dict(axle, TwinTyres=True)]},
                                          **(vehicle or {})})
    write_json(folder / "parts" / "my engine.veng", 3, {
        "Displacement": 12000.0, "IdlingSpeed": 600.0, "WHTC-Urban": 1.0, "WHTC-Rural": 1.0, "WHTC-Motorway": 1.0,
        "FullLoadCurve": "curves\\full load.vfld", "FuelMap": "curves\\fuel map.vmap", **(engine or {})})
    write(folder / "parts" / "curves" / "full load.vfld",
          "# engine speed, full load, drag\nn in rpm,M_max in Nm,M_min in Nm\n600,1000,-100\n\n2000,1500,-200  # end\n", bom=True)
    write(folder / "parts" / "curves" / "fuel map.vmap",
          "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n600,-100,0\n600,1000,10000\n2000,-200,0\n2000,1500,40000\n", bom=True)
    write(folder / "gears" / "gear loss.vtlm", LOSS_MAP, bom=True)
    write_json(folder / "box.vgbx", 5, {"GearboxType": "AMT", "Gears": [
        {"Ratio": 2.5, "LossMap": "gears\\gear loss.vtlm"},
        {"Ratio": 3.0, "LossMap": "gears\\gear loss.vtlm", "FullLoadCurve": "<NOFILE>"},
        {"Ratio": 1.0, "LossMap": "gears\\gear loss.vtlm"}], **(gearbox or {})})
    body = {"VehicleFile": "truck.vveh", "EngineFile": "parts\\my engine.veng", "GearboxFile": "box.vgbx", **(job or {})}
    return write_json(folder / "small job.vecto", 2, {k: v for k, v in body.items() if v is not None})


def test_small_job_bom_and_backslashes(tmp_path):
    job = files.read_job(small_job(tmp_path))
    assert job.gear_ratios == [3.0, 1.0] and job.axle_ratio == 2.5
    assert job.full_load == {"speed_rpm": [600, 2000], "full_load_torque_nm": [1000, 1500], "drag_torque_nm": [-100, -200]}
    assert job.files["full load"] == tmp_path / "parts" / "curves" / "full load.vfld"
    assert job.fuel_map["fuel_g_per_h"] == [0, 10000, 0, 40000]


def test_efficiency_loss_map_and_retarder(tmp_path):
    write(tmp_path / "ret.vrlm", "Retarder Speed [rpm],Loss Torque [Nm]\n0,10\n2000,18\n")
    gears = [{"Ratio": 2.5, "LossMap": 0.96}, {"Ratio": 3.0, "LossMap": "0.98"}]
    job = files.read_job(small_job(tmp_path, gearbox={"Gears": gears},
                                   vehicle={"Retarder": {"Type": "Secondary", "Ratio": 1.0, "File": "ret.vrlm"}}))
    assert job.axle_loss_map == {"efficiency": 0.96} and job.gear_loss_maps == [{"efficiency": 0.98}]
    assert job.retarder == {"type": "Secondary", "ratio": 1.0,
                            "loss_map": {"speed_rpm": [0, 2000], "loss_torque_nm": [10, 18]}}


def test_case_only_mismatch_is_accepted(tmp_path):
    job = files.read_job(small_job(tmp_path, job={"VehicleFile": "TRUCK.VVEH"}))
    assert job.files["vehicle"].name == "truck.vveh"


def test_missing_field(tmp_path):
    error = input_error(files.read_job, small_job(tmp_path, job={"GearboxFile": None}))
    assert error.field == "small job.vecto: Body.GearboxFile" and "missing" in error.reason
    error = input_error(files.read_job, small_job(tmp_path, vehicle={"AxleConfig": {"Type": "4x2", "Axles": [{}, {}]}}))
    assert error.field == "truck.vveh: Body.AxleConfig.Axles[0].Wheels"


def test_missing_referenced_file(tmp_path):
    error = input_error(files.read_job, small_job(tmp_path, engine={"FuelMap": "curves\\no such map.vmap"}))
    assert error.field == "my engine.veng: Body.FuelMap" and "curves\\no such map.vmap" in error.reason
    error = input_error(files.read_job, small_job(tmp_path, engine={"FuelMap": "<NOFILE>"}))
    assert error.field == "my engine.veng: Body.FuelMap"


def test_bad_number_names_row_and_column(tmp_path):
    job = small_job(tmp_path)
    write(tmp_path / "parts" / "curves" / "fuel map.vmap",
          "engine speed [rpm],torque [Nm],fuel consumption [g/h]\n# comment line\n600,-100,0\n600,1e3x,10000\n2000,-200,0\n2000,1500,4\n")
    error = input_error(files.read_job, job)
    assert error.field == "fuel map.vmap: row 4, column torque" and "1e3x" in error.reason


def test_wrong_column_count(tmp_path):
    job = small_job(tmp_path)
    write(tmp_path / "gears" / "gear loss.vtlm", LOSS_MAP + "3000,200,3,4,5\n")
    error = input_error(files.read_job, job)
    assert error.field == "gear loss.vtlm: row 6" and "5 values" in error.reason
    write(tmp_path / "gears" / "gear loss.vtlm", LOSS_MAP + "3000,200\n")  # too short: torque loss missing
    assert input_error(files.read_job, job).field == "gear loss.vtlm: row 6, column Torque Loss"


def test_bad_json_and_versions(tmp_path):
    job = small_job(tmp_path)
    write(tmp_path / "box.vgbx", '{"Header": {"FileVersion": 5}, "Body": {"Gears": [}', bom=True)
    error = input_error(files.read_job, job)
    assert error.field == "box.vgbx" and "JSON" in error.reason
    write_json(tmp_path / "box.vgbx", 6, {"Gears": []})
    assert input_error(files.read_job, job).field == "box.vgbx: Header.FileVersion"
    write(tmp_path / "box.vgbx", '{"Header": {"FileVersion": 5}}')
    assert input_error(files.read_job, job).field == "box.vgbx: Body"
    write(tmp_path / "box.vgbx", "[1, 2]")
    assert input_error(files.read_json, tmp_path / "box.vgbx").field == "box.vgbx"
    write_json(tmp_path / "box.vgbx", 5, {"Gears": [{"Ratio": "high", "LossMap": 0.9}, {"Ratio": 1, "LossMap": 0.9}]})
    assert input_error(files.read_job, job).field == "box.vgbx: Body.Gears[0].Ratio"
    assert input_error(files.read_job, tmp_path / "absent.vecto").field == "absent.vecto"


def test_read_table_rules(tmp_path):
    table = files.read_table(write(tmp_path / "a.csv", "<s> [m], V [km/h] ,grad [%]\n\n0,0,1 # start\n10,50,-2\n", bom=True))
    assert table.columns == ["s", "V", "grad"] and table.lines == [3, 4]
    assert table.col("v").tolist() == [0, 50]  # case-insensitive
    assert table.col("speed", 1).tolist() == [0, 50]  # position fallback
    assert input_error(table.col, "speed").field == "a.csv"
    headerless = files.read_table(write(tmp_path / "b.csv", "1,2.5e1\n-3,.5\n"))
    assert headerless.columns == ["0", "1"] and headerless.data.tolist() == [[1, 25], [-3, 0.5]]
    latin = tmp_path / "c.vacc"
    latin.write_bytes("v [km/h],acc [m/s²],dec [m/s²]\n0,1,-1\n100,0.5,-0.5\n".encode("latin-1"))
    assert files.read_vacc(latin)["dec_mps2"] == [-1, -0.5]
    for text in ("", "# only a comment\n", "a,b\n"):
        assert input_error(files.read_table, write(tmp_path / "d.csv", text)).field == "d.csv"
    assert input_error(files.read_table, write(tmp_path / "e.csv", "a,b\n1,nan\n")).field == "e.csv: row 2, column b"
    assert input_error(files.read_vmap, write(tmp_path / "f.vmap", "a,b,c\n1,2,3\n")).field == "f.vmap"  # < 4 rows


def test_vdri_unknown_column(tmp_path):
    assert files.read_vdri(write(tmp_path / "a.vdri", "<s>,<v>,<Aux_X>\n0,0,1\n"))["Aux_X"] == [1]
    error = input_error(files.read_vdri, write(tmp_path / "b.vdri", "<s>,<v>,<speed>\n0,0,1\n"))
    assert error.field == "b.vdri: column speed"


def test_vsum_and_vmod_malformed(tmp_path):
    rows = files.read_vsum(write(tmp_path / "a.vsum", "Job [-],CO2 [g/km],Status\n0-0,,Success\n1,2.5,-\n", bom=True))
    assert rows == [{"Job [-]": "0-0", "CO2 [g/km]": None, "Status": "Success"},
                    {"Job [-]": 1.0, "CO2 [g/km]": 2.5, "Status": "-"}]
    assert input_error(files.read_vsum, write(tmp_path / "b.vsum", "a,b\n1\n")).field == "b.vsum: row 2"
    frame = files.read_vmod(write(tmp_path / "a.vmod", "time [s],v_targ,FC-AUXc [g/h]\n0.5,10,-\n1.5,,3\n"))
    assert frame.columns.tolist() == ["time [s]", "v_targ", "FC-AUXc [g/h]"]
    assert frame["time [s]"].tolist() == [0.5, 1.5] and frame["v_targ"].isna().tolist() == [False, True]
    error = input_error(files.read_vmod, write(tmp_path / "b.vmod", "time [s],n [1/min]\n0.5,600\n1.5,fast\n"))
    assert error.field == "b.vmod: row 3, column n [1/min]"
