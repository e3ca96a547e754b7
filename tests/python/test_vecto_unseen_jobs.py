"""`hes vecto run`, `hes vecto import` and `hes vecto compare` on VECTO jobs that are not the two
reference jobs: variants of them built here at test time from ../shared/reference (other axle
configurations and classes, gearbox types, driver settings, engineering-mode gearbox fields,
.vsum files without some columns, a declaration mission HES cannot drive). Each either runs
with a result that follows from the unchanged job, or fails with one line naming the file, the
field and the reason. The reference data is third party: copied into tmp_path, never into the
repository."""
import json
import shutil

import numpy as np
import pytest

import hes
import hes.vecto
from hes import cli
from hes.vecto import files, mission_compare, run as vrun

from conftest import REPO

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
STEM_40T = "40t_Long_Haul_Truck"
RESULTS_40T_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"
RESULTS_40T_22 = VECTO / "40t-long-haul-truck" / "results-vecto-2.2"
RESULTS_12T_22 = VECTO / "12t-delivery-truck" / "results-vecto-2.2"
pytestmark = pytest.mark.skipif(not (VECTO / "40t-long-haul-truck" / f"{STEM_40T}.vecto").exists(),
                                reason=f"VECTO reference data not found at {VECTO}")


def job_40t(folder, vehicle=None, gearbox=None, job=None, engineering=False):
    """The 40 t job copied to `folder` (results left out), its JSON bodies changed by the callables."""
    shutil.copytree(VECTO / "40t-long-haul-truck", folder, ignore=shutil.ignore_patterns("results-*"))
    edits = {"vveh": vehicle, "vgbx": gearbox, "vecto": job, "veng": None}
    for ext, change in edits.items():
        path = folder / f"{STEM_40T}.{ext}"
        doc = json.loads(path.read_text(encoding="utf-8-sig"))
        if engineering:
            doc["Body"]["SavedInDeclMode"] = False
        if change:
            change(doc["Body"])
        path.write_text("\ufeff" + json.dumps(doc, indent=2), encoding="utf-8")
    return folder / f"{STEM_40T}.vecto"


def engineering_40t(folder, gearbox=None, job=None, cycle="cycles\\RD copy.vdri"):
    """An engineering-mode 40 t: its own loading and axle shares, the Regional Delivery cycle copied
    into a subfolder (named with a Windows separator and a space), no auxiliaries."""
    def vehicle(b):
        b.update(Loading=12000.0, CurbWeightExtra=7500.0)
        for axle, share in zip(b["AxleConfig"]["Axles"], (0.45, 0.55)):
            axle["AxleWeightShare"] = share

    def job_body(b):
        b.update(Cycles=[cycle], Aux=[])
        if job:
            job(b)

    path = job_40t(folder, vehicle=vehicle, gearbox=gearbox, job=job_body, engineering=True)
    (folder / "cycles").mkdir()
    shutil.copy(DECLARATION / "MissionCycles" / "RegionalDelivery.vdri", folder / "cycles" / "RD copy.vdri")
    return path


def error_of(call, *args, **kwargs):
    with pytest.raises(hes.InputError) as info:
        call(*args, **kwargs)
    return info.value


def one_line_exit_2(argv, capsys):
    assert cli.main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hes: error: "), err
    return err.strip()


def axle(twin):
    return {"Inertia": 14.9, "Wheels": "315/70 R22.5", "AxleWeightShare": 0.0, "TwinTyres": twin, "RRCISO": 0.0065,
            "FzISO": 31300.0}


# ------------------------------------------------------------------ axles against the segment table

def test_fewer_axles_than_the_segment_needs_is_one_line(tmp_path, capsys):
    # A 6x2 tractor is class 10, whose segment row gives three axle load shares (15/10/20 on LH).
    job = job_40t(tmp_path / "j", vehicle=lambda b: b["AxleConfig"].update(Type="6x2"))
    e = error_of(vrun.plan_job, job, DECLARATION)
    assert e.field == f"{STEM_40T}.vveh: Body.AxleConfig.Axles"
    assert e.reason == "2 axles given, HDV class 10 (6x2) needs 3 (one per axle load share of the segment table)"
    for command in ("run", "import"):
        err = one_line_exit_2(["vecto", command, job, "--declaration", DECLARATION, "--out", tmp_path / "o"], capsys)
        assert err == f"hes: error: {e.field}: {e.reason}"


def test_an_axle_beyond_the_segments_is_not_part_of_the_vehicle(tmp_path):
    # VECTO 3.0.1 uses the first axles, one per load share; a third axle on a 4x2 changes nothing,
    # neither the rolling resistance nor the wheels' inertia (it was counted in the inertia before).
    base = hes.vecto.load_job(job_40t(tmp_path / "a"), DECLARATION)
    extra = hes.vecto.load_job(job_40t(tmp_path / "b", vehicle=lambda b: b["AxleConfig"]["Axles"].append(axle(False))),
                               DECLARATION)
    assert [r.name for r in extra] == [r.name for r in base]
    for a, b in zip(base, extra):
        assert b.vehicle["vehicle"] == a.vehicle["vehicle"]
        assert any("1 axle(s) beyond the 2 of HDV class 5 (4x2) not used" in n for n in b.vehicle["source"]["import_notes"])


def test_a_three_axle_tractor_runs_its_class_10_missions(tmp_path):
    job = job_40t(tmp_path / "j", vehicle=lambda b: (b["AxleConfig"].update(Type="6x2"),
                                                      b["AxleConfig"]["Axles"].append(axle(False))))
    plan = vrun.plan_job(job, DECLARATION)
    assert str(plan.hdv_class) == "10"
    assert [(r.mission, r.loading) for r in plan.runs] == [(m, l) for m in ("LongHaul", "RegionalDelivery")
                                                           for l in ("empty", "reference", "full")]
    axles = plan.runs[0].vehicle["vehicle"]["axles"]
    # Three truck axles (15/10/20 %) and two trailer axles sharing 55 %, shares normalised to 1.
    assert len(axles) == 5 and sum(a["load_share"] for a in axles) == pytest.approx(1)
    assert [a["load_share"] for a in axles[:3]] == pytest.approx([0.15, 0.10, 0.20])


# ------------------------------------------------------------------ gearbox types

@pytest.mark.parametrize("kind, reason", [
    ("ATSerial", "'ATSerial' is a VECTO gearbox type HES does not simulate (torque-converter automatics and custom "
                 "boxes); HES simulates MT and AMT"),
    ("SMT", "'SMT' is not a VECTO gearbox type (MT, AMT, AT, ATSerial, ATPowerSplit, Custom); HES simulates MT and AMT"),
])
def test_gearbox_types_hes_does_not_simulate(kind, reason, tmp_path, capsys):
    job = job_40t(tmp_path / "j", gearbox=lambda b: b.update(GearboxType=kind))
    err = one_line_exit_2(["vecto", "run", job, "--declaration", DECLARATION, "--out", tmp_path / "o"], capsys)
    assert err == f"hes: error: {STEM_40T}.vgbx: Body.GearboxType: {reason}"


# ------------------------------------------------------------------ driver settings

ECOROLL = ("'EcoRoll' is not simulated by HES: its VECTO driver always allows overspeed (+5 km/h downhill), as VECTO "
           "runs Mode 'OverSpeed'; with 'EcoRoll' VECTO 3.0.1 has no overspeed")


def test_eco_roll_is_refused_in_both_modes(tmp_path, capsys):
    # 3.0.1 reads OverSpeedEcoRoll.Mode even in declaration mode; EcoRoll there means no overspeed,
    # which HES's VECTO driver cannot do: it was run as OverSpeed before.
    def eco(b):
        b["OverSpeedEcoRoll"]["Mode"] = "EcoRoll"

    job = job_40t(tmp_path / "d", job=eco)
    expected = f"hes: error: {STEM_40T}.vecto: Body.OverSpeedEcoRoll.Mode: {ECOROLL}"
    assert one_line_exit_2(["vecto", "run", job, "--declaration", DECLARATION, "--out", tmp_path / "o"], capsys) == expected
    assert one_line_exit_2(["vecto", "compare", job, RESULTS_40T_301, "--missions", "--declaration", DECLARATION],
                           capsys) == expected
    assert error_of(vrun.plan_job, engineering_40t(tmp_path / "e", job=eco)).field == \
        f"{STEM_40T}.vecto: Body.OverSpeedEcoRoll.Mode"


def test_declaration_mode_ignores_the_jobs_lac_settings_as_vecto_does(tmp_path):
    job = job_40t(tmp_path / "d", job=lambda b: b["LAC"].update(Enabled=False, Dec=-1.0))
    assert len(vrun.plan_job(job, DECLARATION).runs) == 6


@pytest.mark.parametrize("group, key, value", [("LAC", "Enabled", False), ("LAC", "Dec", -0.3), ("LAC", "MinSpeed", 60.0),
                                               ("OverSpeedEcoRoll", "OverSpeed", 10.0)])
def test_engineering_driver_settings_hes_does_not_simulate(group, key, value, tmp_path):
    job = engineering_40t(tmp_path / "e", job=lambda b: b[group].update({key: value}))
    e = error_of(vrun.plan_job, job)
    assert e.field == f"{STEM_40T}.vecto: Body.{group}.{key}"
    assert e.reason.startswith(f"'{json.dumps(value)}' is not simulated by HES: its VECTO driver uses VECTO's declaration value")


# ------------------------------------------------------------------ engineering-mode gearbox

def test_engineering_gearbox_fields_are_read_from_the_vgbx(tmp_path):
    # TqReserve (it was looked up as "TorqueReserve" and always defaulted to 20 %), StartTqReserve,
    # SkipGears, and the gearbox's inertia as the model option at the gearbox input.
    job = engineering_40t(tmp_path / "e", gearbox=lambda b: b.update(TqReserve=30.0, StartTqReserve=25.0, SkipGears=False,
                                                                     Inertia=1.5))
    plan = vrun.plan_job(job)
    gearbox = plan.runs[0].vehicle["gearbox"]
    assert (gearbox["torque_reserve"], gearbox["start_torque_reserve"], gearbox["skip_gears"]) == (0.3, 0.25, False)
    assert plan.runs[0].model_options == {"gearbox_inertia_kgm2": 1.5}
    # VECTO's shift strategy here has the declaration torque reserve built in: refused for it.
    e = error_of(vrun.execute, plan, shift_strategy="vecto")
    assert e.field == f"{STEM_40T}.vgbx: Body.TqReserve"
    assert e.reason.startswith("30 % is not simulated with VECTO's shift strategy in HES")


def test_engineering_gearbox_inertia_adds_rotating_energy(tmp_path):
    base = vrun.run_job(engineering_40t(tmp_path / "a"), shift_strategy="hes", record_steps=False)
    heavy = vrun.run_job(engineering_40t(tmp_path / "b", gearbox=lambda b: b.update(Inertia=5.0)), shift_strategy="hes",
                         record_steps=False)
    a, b = base.summary.iloc[0], heavy.summary.iloc[0]
    assert a["status"] == b["status"] == "Success"
    assert a["distance_km"] == pytest.approx(25.836, abs=1e-6) and b["distance_km"] == pytest.approx(25.836, abs=1e-6)
    assert base.results[a["run"]].summary["energy_kwh"].get("gearbox_inertia", 0.0) == 0.0
    assert heavy.results[b["run"]].summary["energy_kwh"]["gearbox_inertia"] != 0.0


@pytest.mark.parametrize("gearbox, field", [
    (lambda b: b["TorqueConverter"].update(Enabled=True), "Body.TorqueConverter.Enabled"),
    (lambda b: b["Gears"][1].update(TCactive=True), "Body.Gears[1].TCactive"),
])
def test_engineering_torque_converter_is_refused(gearbox, field, tmp_path):
    e = error_of(vrun.plan_job, engineering_40t(tmp_path / "e", gearbox=gearbox))
    assert e.field == f"{STEM_40T}.vgbx: {field}"
    assert e.reason == "a torque converter is not simulated by HES (MT or AMT gearboxes without one)"


def test_engineering_aux_without_a_vaux_file_is_refused(tmp_path):
    # The declaration job's aux list (technologies, no .vaux) in an engineering job had no power at all.
    job = engineering_40t(tmp_path / "e", job=lambda b: b.update(Aux=[{"ID": "FAN", "Type": "Fan", "Path": "<NOFILE>",
                                                                      "Technology": "Crankshaft mounted - Electronically controlled visco clutch"}]))
    e = error_of(vrun.plan_job, job)
    assert e.field == f"{STEM_40T}.vecto: Body.Aux[0]"
    assert e.reason.startswith("an engineering-mode auxiliary without a .vaux file is not simulated by HES")


def test_engineering_time_cycle_with_crlf_and_bom_runs_as_with_lf(tmp_path):
    t = np.arange(0, 301)
    v = np.minimum(t * 2.0, 60.0)
    v[270:] = np.maximum(60 - (t[270:] - 270) * 2.0, 0)
    rows = [f"{a},{b:g},{1.0 if 100 < a < 200 else 0:g}" for a, b in zip(t, v)]
    out = {}
    for name, nl, bom in (("lf", "\n", ""), ("crlf", "\r\n", "\ufeff")):
        job = engineering_40t(tmp_path / name, cycle="cycles/my time cycle.vdri")
        (tmp_path / name / "cycles" / "my time cycle.vdri").write_text(bom + "<t>,<v>,<grad>" + nl + nl.join(rows) + nl,
                                                                         encoding="utf-8")
        out[name] = vrun.run_job(job, shift_strategy="hes", record_steps=False).summary.iloc[0]
    assert out["lf"]["status"] == "Success" and out["lf"]["time_s"] == 300
    # The trace's own distance: trapezoid of the 1 Hz samples.
    assert out["lf"]["distance_km"] == pytest.approx(np.sum((v[1:] + v[:-1]) / 2) / 3.6 / 1000, rel=1e-3)
    for column in ("distance_km", "co2_g_per_km", "fc_final_g_per_km"):
        assert out["crlf"][column] == out["lf"][column]


# ------------------------------------------------------------------ a mission HES's driver cannot drive

def test_municipal_utility_drives_its_stretches_between_stops(tmp_path):
    # A rigid 4x2 over 16 t is class 4 (Long Haul, Regional Delivery, Municipal Utility). Municipal
    # Utility has stops whose next row is another stop: the target between them is 0 km/h. The run
    # was Aborted ("cannot drive off"); each such stretch is now driven off and braked onto the next
    # stop within the .vacc limits, so the run covers the whole cycle and halts at every stop.
    job = job_40t(tmp_path / "j", vehicle=lambda b: b.update(VehCat="RigidTruck", MassMax=18.0))
    done = vrun.run_job(job, DECLARATION, missions=["RegionalDelivery", "MunicipalUtility"], loadings=["empty"],
                        record_steps=True)
    rows = done.summary.set_index("run")
    assert rows.loc["RegionalDelivery_empty", "status"] == "Success"
    assert rows.loc["RegionalDelivery_empty", "distance_km"] == pytest.approx(25.836, abs=1e-6)
    assert rows.loc["MunicipalUtility_empty", "status"] == "Success"
    assert rows.loc["MunicipalUtility_empty", "distance_km"] == pytest.approx(9.962, abs=1e-6)
    steps = done.results["MunicipalUtility_empty"].steps
    cycle = np.loadtxt(DECLARATION / "MissionCycles" / "MunicipalUtility.vdri", delimiter=",", skiprows=1, ndmin=2)
    stops = cycle[cycle[:, 3] > 0, 0]  # columns s, v, grad, stop
    at_rest = steps.loc[steps["speed_kmh"] == 0.0, "distance_m"].to_numpy()
    # The vehicle is at rest at every stop of the cycle (within the driver's landing tolerance).
    assert all(np.min(np.abs(at_rest - s)) < 1e-6 for s in stops)
    assert np.isfinite(steps["co2_rate_g_per_s"]).all()
    # The HES driver on the same cycle follows its time trace, built by the same driver without a
    # powertrain: that trace diverged there ("steps.time_s is inf", an internal error); now it
    # covers the cycle too.
    run = next(r for r in hes.vecto.load_job(job, DECLARATION) if r.name == "MunicipalUtility_empty")
    trace = hes.simulate(run.vehicle, run.cycle_path, driver="trace", record_steps=False)
    assert trace.summary["distance_km"] == pytest.approx(9.962, abs=1e-6)
    assert np.isfinite(trace.summary["co2_g_per_km"])


# ------------------------------------------------------------------ VECTO's summaries

def vsum_rows(path, drop=()):
    header, _ = files.read_csv_cells(path, comments=False)
    rows = [{k: v for k, v in r.items() if k not in drop} for r in files.read_vsum(path)]
    return [h for h in header if h not in drop], rows


@pytest.mark.parametrize("drop", [(), ("Status",), ("Eair [kWh]",), ("Status", "Eair [kWh]")])
def test_the_vsum_version_follows_its_co2_basis(drop):
    # 3.0.1 writes CO2 = 3.16 x FC-Map, 2.2 3.16 x FC-Final. A 3.0.1 summary without its Status column
    # was taken for 2.2 and compared on the wrong CO2 basis (MAE 0.94 % instead of 0.11 %).
    assert files.vsum_version(*vsum_rows(RESULTS_40T_301 / f"{STEM_40T}.vsum", drop)) == "3.0.1"
    assert files.vsum_version(*vsum_rows(RESULTS_40T_22 / f"{STEM_40T}.vsum", drop)) == "2.2"
    assert files.vsum_version(*vsum_rows(RESULTS_12T_22 / "12t Delivery Truck.vsum", drop)) == "2.2"


def test_compare_takes_the_vsum_named_after_the_job(tmp_path):
    folder = tmp_path / "results"
    folder.mkdir()
    shutil.copy(RESULTS_40T_22 / f"{STEM_40T}.vsum", folder / "another job.vsum")
    shutil.copy(RESULTS_40T_301 / f"{STEM_40T}.vsum", folder / f"{STEM_40T}.vsum")
    assert files.find_vsum(folder, VECTO / "40t-long-haul-truck" / f"{STEM_40T}.vecto").name == f"{STEM_40T}.vsum"


def test_missions_compare_without_an_fc_map_column(tmp_path):
    # One .vsum row (Regional Delivery empty), FC-Map and Status columns removed: compared on 3.0.1's
    # basis, the CO2 difference as with the whole summary, and no "nan %" in the table.
    text = (RESULTS_40T_301 / f"{STEM_40T}.vsum").read_text(encoding="utf-8-sig").splitlines()
    header = text[0].split(",")
    keep = [i for i, h in enumerate(header) if h not in ("FC-Map [g/km]", "FC-Map [g/h]", "Status")]
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / f"{STEM_40T}.vsum").write_text("\n".join(",".join(line.split(",")[i] for i in keep) for line in text[:2]) + "\n",
                                             encoding="utf-8")
    job = VECTO / "40t-long-haul-truck" / f"{STEM_40T}.vecto"
    c = mission_compare.compare_missions(job, folder, DECLARATION)
    assert c.vecto_version == "3.0.1" and [r.run for r in c.runs] == ["RegionalDelivery_empty"]
    full = vrun.run_job(job, DECLARATION, missions=["RegionalDelivery"], loadings=["empty"], record_steps=False)
    assert c.runs[0].ours["co2_g_per_km"] == full.summary.iloc[0]["co2_g_per_km"]
    assert c.runs[0].difference_percent("co2_g_per_km") == pytest.approx(
        100 * (full.summary.iloc[0]["co2_g_per_km"] / 702.0796 - 1))
    table = c.table()
    assert "nan" not in table
    assert "FC-Map: n/a (no value in the .vsum's column 'FC-Map [g/km]')" in table


# ------------------------------------------------------------------ a gear's own full-load curve

def gear_curve_job(folder, scale):
    """The 40 t with gear 3 given the engine's full-load curve scaled by `scale` as its own."""
    def gearbox(b):
        b["Gears"][3]["FullLoadCurve"] = "gear 3.vfld"

    job = job_40t(folder, gearbox=gearbox)
    lines = (folder / f"{STEM_40T}.vfld").read_text(encoding="utf-8-sig").splitlines()
    rows = [line.split(",") for line in lines[1:] if line.strip()]
    (folder / "gear 3.vfld").write_text(lines[0] + "\n" + "\n".join(
        f"{r[0]},{float(r[1]) * scale:g},{r[2]},{r[3]}" for r in rows) + "\n", encoding="utf-8")
    return job


def test_a_gear_full_load_curve_that_limits_the_engine_is_refused(tmp_path, capsys):
    # It was read and ignored: the gear ran on the engine's full load. 0.8 x 2300 Nm, the first point of
    # the largest shortfall (the engine is flat at 2300 Nm from 1000 rpm).
    job = gear_curve_job(tmp_path / "low", 0.8)
    err = one_line_exit_2(["vecto", "import", job, "--declaration", DECLARATION, "--out", tmp_path / "o"], capsys)
    assert err == (f"hes: error: {STEM_40T}.vgbx: Body.Gears[3].FullLoadCurve: limits the engine's torque in gear 3 "
                   f"(1840 Nm at 1000 rpm, the engine gives 2300 Nm): a gear's own full-load curve is not simulated by HES")


def test_a_gear_full_load_curve_above_the_engines_changes_nothing(tmp_path):
    base = hes.vecto.load_job(job_40t(tmp_path / "a"), DECLARATION)
    same = hes.vecto.load_job(gear_curve_job(tmp_path / "b", 1.0), DECLARATION)
    for a, b in zip(base, same):
        assert {k: v for k, v in b.vehicle.items() if k != "source"} == {k: v for k, v in a.vehicle.items() if k != "source"}
        assert any("Gears[3].FullLoadCurve: at or above the engine's full load" in n for n in b.vehicle["source"]["import_notes"])


# ------------------------------------------------------------------ engineering cycles HES refuses, by file line

def engineering_with_cycle(folder, text):
    job = engineering_40t(folder, cycle="c.vdri")
    (folder / "c.vdri").write_text(text, encoding="utf-8")
    return job


TIME_ROWS = "".join(f"{t},{min(1.5 * t, 50):g},0\n" for t in range(0, 61))


@pytest.mark.parametrize("text, field, reason", [
    # an imposed engine speed was ignored without a word
    ("<t>,<v>,<grad>,<n>\n" + TIME_ROWS.replace(",0\n", ",0,1200\n"), "c.vdri: column n",
     "an engine speed imposed by the cycle is not simulated by HES on a time-based cycle"),
    # the core's messages named "cycle.gear" and its own data row; now the file, its line, its column
    ("<t>,<v>,<grad>,<gear>\n" + TIME_ROWS.replace(",0\n", ",0,15\n"), "c.vdri: row 2, column gear",
     "gear 15 exceeds the gearbox's 12 gears"),
    ("# comment\n<s>,<v>,<grad>,<stop>,<Padd>\n0,0,0,2,0\n100,50,0,0,1\n3000,0,0,2,0\n", "c.vdri: row 4, column Padd",
     "extra auxiliary power per row is not modelled yet (only 0 is accepted)"),
    ("<s>,<v>,<grad>,<stop>\n0,0,0,2\n100,50,0,0\n50,50,0,0\n3000,0,0,2\n", "c.vdri: row 4, column s", "must increase strictly"),
])
def test_engineering_cycle_errors_name_the_file_line_and_column(text, field, reason, tmp_path, capsys):
    job = engineering_with_cycle(tmp_path / "e", text)
    err = one_line_exit_2(["vecto", "run", job, "--out", tmp_path / "o", "--shift-strategy", "hes"], capsys)
    assert err == f"hes: error: {field}: {reason}"


def test_an_unknown_vehicle_category_lists_vectos(tmp_path, capsys):
    job = job_40t(tmp_path / "j", vehicle=lambda b: b.update(VehCat="Truck"))
    err = one_line_exit_2(["vecto", "run", job, "--declaration", DECLARATION, "--out", tmp_path / "o"], capsys)
    assert err == (f"hes: error: {STEM_40T}.vveh: Body.VehCat: unsupported category 'Truck' "
                   f"(VECTO's are RigidTruck, Tractor, CityBus, InterurbanBus, Coach)")


def test_importing_an_engineering_job_says_it_takes_the_declaration_rules(tmp_path):
    # hes vecto import (and compare on VECTO's traces) build the declaration missions; for a job saved in
    # engineering mode that is now written into every vehicle's import notes instead of left unsaid.
    runs = hes.vecto.load_job(engineering_40t(tmp_path / "e"), DECLARATION)
    assert len(runs) == 6
    assert all(any("saved in engineering mode (SavedInDeclMode false); imported by the declaration rules" in n
                   for n in r.vehicle["source"]["import_notes"]) for r in runs)
    # the declaration loading, not the job's own 12000 kg
    assert [round(r.payload_kg) for r in runs[:3]] == [0, 19300, 25400]


def test_missions_compare_of_an_engineering_job_on_its_own_cycle(tmp_path):
    # A VECTO 3.0.1 engineering run's summary row (written here: the job's cycle and loading): matched
    # by the cycle's file name and the .vveh's Loading, CO2 on 3.0.1's basis; no note about a
    # segment's WHTC weights, which an engineering job does not have.
    job = engineering_40t(tmp_path / "e")
    res = tmp_path / "res"
    res.mkdir()
    (res / f"{STEM_40T}.vsum").write_text(
        "Job [-],Input File [-],Cycle [-],Status,time [s],distance [km],speed [km/h],FC-Map [g/km],FC-Final [g/km],"
        "CO2 [g/km],Loading [kg],Eair [kWh]\n"
        f"0-0,{STEM_40T}.vecto,RD copy.vdri,Success,1560.0,25.836,59.6,283.0,283.5,894.28,12000.0,13.0\n", encoding="utf-8")
    c = mission_compare.compare_missions(job, res)
    assert c.vecto_version == "3.0.1" and [r.run for r in c.runs] == ["RD_copy"] and c.runs[0].loading_kg == 12000
    ours = c.runs[0].ours
    assert ours["distance_km"] == pytest.approx(25.836, abs=1e-6)
    assert ours["co2_g_per_km"] == pytest.approx(3.16 * ours["fc_map_g_per_km"], rel=1e-9)
    assert c.runs[0].difference_percent("co2_g_per_km") == pytest.approx(100 * (ours["co2_g_per_km"] / 894.28 - 1))
    assert "segment's last mission" not in c.table()


def test_vmod_of_another_gearbox_names_its_row(tmp_path, capsys):
    # VECTO's Regional Delivery empty trace with gear 13 on its 101st data row (file line 102), compared
    # with the 12-speed job: named by the .vmod line (the core's message named its own sample, one off).
    res = tmp_path / "res"
    res.mkdir()
    lines = (RESULTS_40T_301 / f"{STEM_40T}.vsum").read_text(encoding="utf-8-sig").splitlines()
    (res / f"{STEM_40T}.vsum").write_text("\n".join(lines[:2]) + "\n", encoding="utf-8")
    name = f"{STEM_40T}_RegionalDeliveryEmptyLoading.vmod"
    vmod = (RESULTS_40T_301 / name).read_text(encoding="utf-8-sig").splitlines()
    gear = [c.strip() for c in vmod[0].split(",")].index("Gear [-]")
    row = vmod[101].split(",")
    row[gear] = "13"
    vmod[101] = ",".join(row)
    (res / name).write_text("\n".join(vmod) + "\n", encoding="utf-8")
    err = one_line_exit_2(["vecto", "compare", VECTO / "40t-long-haul-truck" / f"{STEM_40T}.vecto", res, "--declaration",
                           DECLARATION, "--no-plots"], capsys)
    assert err == (f"hes: error: {name}: row 102, column Gear: gear 13, but the job's gearbox has 12 gears "
                   f"(results of another gearbox?)")


# ------------------------------------------------------------------ PT1 in declaration mode

def test_declaration_pt1_is_the_tables_not_the_vfld_column(tmp_path):
    # 3.0.1 ignores the .vfld's PT1 column in declaration mode and takes PT1.csv (notes 1.5); the
    # importer took the column (0.6 s everywhere in both examples), and a .vfld without one gave a
    # vehicle without PT1 (stationary full load for the early upshift). Now both give the table.
    job = job_40t(tmp_path / "a")
    vfld = tmp_path / "a" / f"{STEM_40T}.vfld"
    base = hes.vecto.load_job(job, DECLARATION)[0].vehicle["engine"]["full_load_curve"]
    lines = vfld.read_text(encoding="utf-8-sig").splitlines()
    vfld.write_text("\n".join(",".join(line.split(",")[:3]) for line in lines) + "\n", encoding="utf-8")
    three_columns = hes.vecto.load_job(job, DECLARATION)[0].vehicle["engine"]["full_load_curve"]
    assert three_columns == base
    # PT1.csv at the curve's own speeds (560 ... 2100 rpm, the .vfld's points unchanged), linear in between.
    original = files.read_vfld(VECTO / "40t-long-haul-truck" / f"{STEM_40T}.vfld")
    assert base["speed_rpm"] == original["speed_rpm"] and base["full_load_torque_nm"] == original["full_load_torque_nm"]
    curve = dict(zip((round(n) for n in base["speed_rpm"]), base["pt1_s"]))
    for n, tau in ((800, 0.47), (1000, 0.58), (1200, 0.53), (1400, 0.46), (1800, 0.2), (2000, 0.11), (2100, 0.11)):
        assert curve[n] == pytest.approx(tau, abs=1e-9)
    assert curve[560] == pytest.approx(0.47 * (560 - 400) / 400) and curve[1600] == pytest.approx(0.43 - 0.21 * 100 / 250)


def test_engineering_shift_polygons_run_and_a_bad_one_names_its_file(tmp_path, capsys):
    def gearbox(b):
        for gear in b["Gears"][1:]:
            gear["ShiftPolygon"] = "polys\\shift.vgbs"

    job = engineering_40t(tmp_path / "e", gearbox=gearbox)
    (tmp_path / "e" / "polys").mkdir()
    polygon = tmp_path / "e" / "polys" / "shift.vgbs"
    polygon.write_text("engine torque [Nm],downshift rpm [1/min],upshift rpm [1/min]\n-200,700,1300\n0,700,1300\n"
                       "1000,800,1400\n2500,1000,1600\n", encoding="utf-8")
    plan = vrun.plan_job(job)
    assert plan.runs[0].vehicle["gearbox"]["gears"][0]["shift_polygon"]["upshift_rpm"] == [1300, 1300, 1400, 1600]
    done = vrun.run_job(job, record_steps=False).summary.iloc[0]
    assert done["status"] == "Success" and done["distance_km"] == pytest.approx(25.836, abs=1e-6)
    # A downshift line above the upshift line: named by the .vgbs and its column (it named the .vgbx's gear).
    polygon.write_text("engine torque [Nm],downshift rpm [1/min],upshift rpm [1/min]\n-200,1400,1300\n2500,1500,1600\n",
                       encoding="utf-8")
    err = one_line_exit_2(["vecto", "run", job, "--out", tmp_path / "o"], capsys)
    assert err.startswith("hes: error: shift.vgbs: column downshift rpm: must be positive and below upshift_rpm")


# ------------------------------------------------------------------ a steep climb to a stop

@pytest.mark.parametrize("loading_kg, grade_pct", [(12000.0, 15), (25400.0, 12), (25400.0, 15)])
def test_a_stop_reached_short_on_a_steep_climb_is_still_reached(loading_kg, grade_pct, tmp_path):
    # An engineering 40 t on a long climb to a stop, VECTO's strategy: the traction interruption of
    # its upshifts out of 1st takes all the speed on the grade, and the last one stops the truck a
    # metre short of the stop row. It drives off again and halts on the row (it was Aborted:
    # "cannot drive off"), so the run covers the cycle and ends at rest.
    def vehicle(b):
        b.update(Loading=loading_kg, CurbWeightExtra=7500.0)
        for axle, share in zip(b["AxleConfig"]["Axles"], (0.45, 0.55)):
            axle["AxleWeightShare"] = share

    path = job_40t(tmp_path / "j", vehicle=vehicle, job=lambda b: b.update(Cycles=["steep.vdri"], Aux=[]), engineering=True)
    (tmp_path / "j" / "steep.vdri").write_text(f"<s>,<v>,<grad>,<stop>\n0,0,0,2\n100,50,{grade_pct},0\n3000,0,0,2\n")
    out = vrun.run_job(path, shift_strategy="vecto", record_steps=True)
    row = out.summary.iloc[0]
    assert row["status"] == "Success", row.to_dict()
    assert row["distance_km"] == pytest.approx(3.0, abs=1e-9)
    steps = out.results[row["run"]].steps
    assert steps["distance_m"].iloc[-1] == pytest.approx(3000.0, abs=1e-6)
    assert steps["speed_kmh"].iloc[-1] == 0.0
    assert np.isfinite(steps["co2_rate_g_per_s"]).all()
