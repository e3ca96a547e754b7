"""`hes vecto run` and `hes vecto compare --missions`: the runs a job implies (the segment's
missions and loadings from the declaration tables, or an engineering-mode job's own cycles),
the .vsum-like outputs, the run-by-run comparison with a VECTO .vsum, and bad input. Jobs and
results folders are written by the tests; VECTO's reference jobs are read from ../shared where
present."""
import json
import math
import subprocess

import numpy as np
import pandas as pd
import pytest

import hes
import hes.vecto
from hes import cli
from hes.vecto import mission_compare, run as vrun

from conftest import REPO
from test_vecto_files import small_job, write, write_json

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
JOB_12T = VECTO / "12t-delivery-truck" / "12t Delivery Truck.vecto"
RESULTS_40T_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"
RESULTS_40T_22 = VECTO / "40t-long-haul-truck" / "results-vecto-2.2"
RESULTS_12T_22 = VECTO / "12t-delivery-truck" / "results-vecto-2.2"
needs_reference = pytest.mark.skipif(not JOB_40T.exists(), reason=f"VECTO reference data not found at {VECTO}")
needs_driver = pytest.mark.skipif(not hasattr(hes.vecto, "mission_cycle"),
                                  reason="VECTO's distance-based driver (hes.vecto.mission_cycle, branch vdrive) not in this build")


def error_of(call, *args, **kwargs):
    with pytest.raises(hes.InputError) as info:
        call(*args, **kwargs)
    return info.value


def one_line_exit_2(argv, capsys, *fragments):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hes: error: "), err
    for fragment in fragments:
        assert fragment in err, err
    return err


# ------------------------------------------------------------------ declaration: missions and loadings

@needs_reference
def test_40t_declaration_runs_are_the_segments_missions_and_loadings():
    plan = vrun.plan_job(JOB_40T, DECLARATION)
    assert plan.mode == "declaration" and str(plan.hdv_class) == "5"
    assert [(r.mission, r.loading) for r in plan.runs] == [(m, l) for m in ("LongHaul", "RegionalDelivery")
                                                           for l in ("empty", "reference", "full")]
    # Class 5: body/trailer 7500 kg on 7100 kg curb, GVW 40 t: full = 40000 - 14600 (notes 2.1).
    assert [round(r.loading_kg, 6) for r in plan.runs] == [0, 19300, 25400, 0, 12900, 25400]
    assert all(r.mass_kg == 14600 and r.distance_based for r in plan.runs)
    assert [r.cycle_name for r in plan.runs] == ["LongHaul.vdri"] * 3 + ["RegionalDelivery.vdri"] * 3
    # The declaration tables and the mission cycles are inputs, with their digests.
    assert str(DECLARATION / "SegmentTable.csv") in plan.inputs and str(DECLARATION / "MissionCycles" / "LongHaul.vdri") in plan.inputs


@needs_reference
def test_12t_declaration_runs_and_the_uncapped_reference_load():
    plan = vrun.plan_job(JOB_12T, DECLARATION)
    assert str(plan.hdv_class) == "2" and len(plan.runs) == 9
    assert list(dict.fromkeys(r.mission for r in plan.runs)) == ["LongHaul", "RegionalDelivery", "UrbanDelivery"]
    loads = {(r.mission, r.loading): r.loading_kg for r in plan.runs}
    # GVW 11.9 t: full = 11900 - 1900 - 5850 = 4150; LH reference 0.5882 GVW - 2511.8 = 4487.78 (3.0.1 keeps it),
    # RD/UD reference 0.3941 GVW - 1705.9 = 2983.89 (notes 2.1).
    assert loads[("LongHaul", "full")] == pytest.approx(4150)
    assert loads[("LongHaul", "reference")] == pytest.approx(0.5882 * 11900 - 2511.8)
    assert loads[("UrbanDelivery", "reference")] == pytest.approx(0.3941 * 11900 - 1705.9)
    lh_ref = next(r for r in plan.runs if r.name == "LongHaul_reference")
    assert any("exceeds the full payload" in n for n in lh_ref.notes)


@needs_reference
def test_mission_and_loading_selection_and_unknown_names():
    plan = vrun.plan_job(JOB_12T, DECLARATION, missions=["urban delivery", "Long_Haul"], loadings=["full"])
    assert [r.name for r in plan.runs] == ["LongHaul_full", "UrbanDelivery_full"]
    e = error_of(vrun.plan_job, JOB_40T, DECLARATION, missions=["Coach"])
    assert e.field == "--missions" and "'Coach'" in e.reason and "LongHaul, RegionalDelivery" in e.reason
    e = error_of(vrun.plan_job, JOB_40T, DECLARATION, loadings=["low"])
    assert e.field == "--loadings" and "empty, reference, full" in e.reason


@needs_reference
def test_missing_mission_cycle_file_is_one_line(tmp_path, capsys):
    declaration = tmp_path / "decl"
    import shutil
    shutil.copytree(DECLARATION, declaration)  # a scratch copy in tmp_path, never in the repo
    (declaration / "MissionCycles" / "RegionalDelivery.vdri").unlink()
    one_line_exit_2(["vecto", "run", str(JOB_40T), "--declaration", str(declaration), "--out", str(tmp_path / "o")],
                    capsys, "MissionCycles", "RegionalDelivery.vdri not found")
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ engineering mode

CYCLE_A = "<t>,<v>,<grad>\n" + "".join(f"{t},{v:g},0\n" for t, v in
                                        zip(range(0, 101), np.interp(range(0, 101), [0, 2, 32, 70, 90, 100], [0, 0, 36, 36, 0, 0])))
CYCLE_B = "t [s],v [km/h],grad [%]\n" + "".join(f"{t},{v:g},1.0\n" for t, v in
                                                 zip(range(0, 61), np.interp(range(0, 61), [0, 20, 50, 60], [0, 20, 20, 0])))


def engineering_job(folder, cycles=("cycles\\city a.vdri", "b.vdri"), loading=10000.0, **job):
    axle = {"Wheels": "315/70 R22.5", "TwinTyres": False, "RRCISO": 0.006, "FzISO": 31300.0, "Inertia": 14.9,
            "AxleWeightShare": 0.4}
    path = small_job(folder, job={"SavedInDeclMode": False, "Cycles": list(cycles), "VACC": "<NOFILE>", **job},
                     engine={"Inertia": 5.0},
                     vehicle={"CurbWeightExtra": 7500.0, "Loading": loading, "rdyn": 488.0, "CdCorrMode": "CdOfVdecl",
                              "AxleConfig": {"Type": "4x2", "Axles": [axle, dict(axle, TwinTyres=True, AxleWeightShare=0.6)]}})
    write(folder / "cycles" / "city a.vdri", CYCLE_A)
    write(folder / "b.vdri", CYCLE_B)
    return path


def test_engineering_job_runs_its_own_cycles_with_its_own_loading(tmp_path):
    job = engineering_job(tmp_path / "job")
    plan = vrun.plan_job(job)
    assert plan.mode == "engineering" and [r.name for r in plan.runs] == ["city_a", "b"]
    r = plan.runs[0]
    assert r.loading == "job" and r.loading_kg == 10000 and r.mass_kg == 7000 + 7500 and not r.distance_based
    v = r.vehicle["vehicle"]
    # The .vveh's own values: rdyn in mm, wheel inertia = wheels x axle inertia, shares as given.
    assert v["tyre_dynamic_radius_m"] == pytest.approx(0.488)
    assert v["wheels_inertia_kgm2"] == pytest.approx(2 * 14.9 + 4 * 14.9)
    assert [a["load_share"] for a in v["axles"]] == pytest.approx([0.4, 0.6])
    assert r.vehicle["engine"]["inertia_kgm2"] == 5.0
    assert vrun.plan_job(job, missions=["b"]).runs[0].name == "b"


def test_engineering_outputs_columns_and_physics(tmp_path):
    job = engineering_job(tmp_path / "job")
    out = tmp_path / "out"
    done = vrun.run_job(job, out=out, workers=2)
    table = pd.read_csv(out / "summary.csv")
    assert list(table.columns) == list(vrun.SUMMARY_COLUMNS)
    assert list(table["run"]) == ["city_a", "b"] and set(table["status"]) == {"Success"}
    steps = {name: pd.read_csv(out / "steps" / f"{name}.csv") for name in ("city_a", "b")}
    cycles = {"city_a": CYCLE_A, "b": CYCLE_B}
    for _, row in table.iterrows():
        # The trace's distance, by hand: the trapezoid of the 1 Hz speed samples.
        trace = pd.read_csv(__import__("io").StringIO(cycles[row["run"]]))
        speed = trace.iloc[:, 1].to_numpy() / 3.6
        assert row["distance_km"] == pytest.approx(float(np.sum((speed[1:] + speed[:-1]) / 2)) / 1000, rel=1e-3)
        assert row["time_s"] == pytest.approx(len(speed) - 1)
        assert row["speed_kmh"] == pytest.approx(row["distance_km"] / row["time_s"] * 3600)
        assert row["total_mass_kg"] == 7000 + 7500 + 10000 and row["loading_kg"] == 10000
        # VECTO 3.0.1's definitions (notes 1.13): CO2 = 3.16 x FC-Map, l/100km at 0.832 kg/l, per tonne of loading.
        assert row["co2_g_per_km"] == pytest.approx(3.16 * row["fc_map_g_per_km"], rel=1e-9)
        assert row["fc_final_l_per_100km"] == pytest.approx(row["fc_final_g_per_km"] / 8.32)
        assert row["co2_g_per_tkm"] == pytest.approx(row["co2_g_per_km"] / 10)
        assert row["fc_map_g_per_h"] == pytest.approx(row["fc_map_g_per_km"] * row["speed_kmh"])
        # The step table integrates to the summary.
        s = steps[row["run"]]
        assert s["distance_m"].iloc[-1] / 1000 == pytest.approx(row["distance_km"])
        assert (s["engine_kw"].clip(lower=0) * s["step_duration_s"]).sum() / 3600 == pytest.approx(row["epos_ice_kwh"], rel=1e-6)
    b = table.set_index("run").loc["b"]
    assert b["egrad_kwh"] > 0  # 1 % up the whole way
    document = json.loads((out / "run.json").read_text())
    assert document["mode"] == "engineering" and document["options"]["model"] == "vecto"
    assert set(document["inputs_sha256"]) >= {str(job), str(tmp_path / "job" / "b.vdri")}
    assert all(len(d) == 64 for d in document["inputs_sha256"].values())
    assert document["vsum_columns"]["co2_g_per_km"] == "CO2 [g/km]"
    assert done.summary["co2_g_per_km"].tolist() == pytest.approx(table["co2_g_per_km"].tolist(), rel=1e-9)
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert not (out / "summary.parquet").exists()
    else:
        assert pd.read_parquet(out / "summary.parquet")["co2_g_per_km"].tolist() == done.summary["co2_g_per_km"].tolist()
    # No temporary files left behind.
    assert not [p for p in out.rglob("*.tmp")]


def test_engineering_bad_inputs_are_one_line(tmp_path, capsys):
    job = engineering_job(tmp_path / "a", cycles=("cycles\\city a.vdri", "no such cycle.vdri"))
    one_line_exit_2(["vecto", "run", str(job), "--out", str(tmp_path / "o")], capsys,
                    "small job.vecto: Body.Cycles[1]", "no such cycle.vdri")
    job = engineering_job(tmp_path / "b")
    one_line_exit_2(["vecto", "run", str(job), "--missions", "c", "--out", str(tmp_path / "o")], capsys,
                    "--missions", "city a, b")
    job = engineering_job(tmp_path / "c", Aux=[{"ID": "ALT", "Type": "Alternator", "Path": "alt.vaux"}])
    one_line_exit_2(["vecto", "run", str(job), "--out", str(tmp_path / "o")], capsys, "Body.Aux[0].Path", ".vaux")
    job = engineering_job(tmp_path / "d")
    write(tmp_path / "d" / "b.vdri", "<t>,<v>,<wind>\n0,0,1\n1,2,1\n")
    one_line_exit_2(["vecto", "run", str(job), "--out", str(tmp_path / "o")], capsys, "b.vdri: column wind")
    # An output folder inside the job's folder may not replace an input.
    job = engineering_job(tmp_path / "e", cycles=("summary.csv",))
    write(tmp_path / "e" / "summary.csv", CYCLE_B)
    one_line_exit_2(["vecto", "run", str(job), "--out", str(tmp_path / "e")], capsys, "--out", "is an input of this run")
    assert (tmp_path / "e" / "summary.csv").read_text() == CYCLE_B
    assert not (tmp_path / "o").exists()


def test_hes_vecto_run_as_a_process(tmp_path, hes_command):
    job = engineering_job(tmp_path / "job")
    done = subprocess.run([hes_command, "vecto", "run", str(job), "--out", str(tmp_path / "out"), "--no-steps"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "| city_a | city a.vdri | 10000.00 | Success |" in done.stdout
    assert (tmp_path / "out" / "summary.csv").exists() and not (tmp_path / "out" / "steps").exists()


# ------------------------------------------------------------------ compare --missions on a synthetic .vsum

VSUM_HEAD = ("Job [-],Input File [-],Cycle [-],Status,time [s],distance [km],speed [km/h],FC-Map [g/km],"
             "FC-Final [g/km],CO2 [g/km],Mass [kg],Loading [kg],Eair [kWh]\n")


def synthetic_results(folder, ours: pd.DataFrame, co2_factor=1.02, distance_factor=1.0, drop=None):
    """A 3.0.1-style .vsum from our own runs: CO2 and fuel scaled by co2_factor, the distance of the
    second run by distance_factor, and a third, aborted row."""
    rows = []
    for i, (_, r) in enumerate(ours.iterrows()):
        km = r["distance_km"] * (distance_factor if i == 1 else 1.0)
        rows.append(f"0-{i},small job.vecto,{r['cycle']},Success,{r['time_s']},{km},{km / r['time_s'] * 3600},"
                    f"{r['fc_map_g_per_km'] * co2_factor},{r['fc_final_g_per_km'] * co2_factor},{r['co2_g_per_km'] * co2_factor},"
                    f"{r['mass_kg']},{r['loading_kg']},1.0\n")
    rows.append("0-9,small job.vecto,b.vdri,Aborted - the vehicle cannot follow the cycle,,,,,,,14500,10000,\n")
    rows.append("1-0,Jobs\\other.vecto,b.vdri,Success,60,0.25,15,200,200,632,14500,10000,1.0\n")
    head = VSUM_HEAD if drop is None else VSUM_HEAD.replace(drop + ",", "")
    if drop:
        index = VSUM_HEAD.strip().split(",").index(drop)
        rows = [",".join(c for j, c in enumerate(line.rstrip("\n").split(",")) if j != index) + "\n" for line in rows]
    write(folder / "small job.vsum", head + "".join(rows))
    return folder


def test_compare_missions_run_by_run_on_a_synthetic_vsum(tmp_path, capsys):
    job = engineering_job(tmp_path / "job")
    ours = vrun.run_job(job, record_steps=False).summary
    results = synthetic_results(tmp_path / "results", ours, co2_factor=1.02, distance_factor=1.005)
    c = mission_compare.compare_missions(job, results)
    assert c.vecto_version == "3.0.1" and [r.run for r in c.runs] == ["city_a", "b"]
    # VECTO's CO2 is ours x 1.02, so ours is 1/1.02 - 1 = -1.96 % off on every run.
    for r in c.runs:
        assert r.difference_percent("co2_g_per_km") == pytest.approx(100 * (1 / 1.02 - 1), abs=1e-6)
        assert r.difference_percent("time_s") == pytest.approx(0, abs=1e-9)
    assert c.mean_absolute_error_percent() == pytest.approx(100 * (1 - 1 / 1.02), abs=1e-6)
    assert c.runs[1].difference_percent("distance_km") == pytest.approx(100 * (1 / 1.005 - 1), abs=1e-6)
    assert any("b: distance" in w and "over 0.1 %" in w for w in c.warnings())
    assert not any("city_a: distance" in w for w in c.warnings())
    assert len(c.excluded) == 2 and c.excluded[0]["reason"].startswith("VECTO status 'Aborted")
    assert c.excluded[1]["reason"] == "a run of another job ('Jobs\\other.vecto')"
    # The command line: the same table and the report files.
    assert cli.main(["vecto", "compare", str(job), str(results), "--missions", "--out", str(tmp_path / "rep")]) == 0
    text = capsys.readouterr().out
    assert "CO2: mean absolute error 1.961 % over 2 runs" in text and "EXCLUDED: VECTO run 0-9" in text
    frame = pd.read_csv(tmp_path / "rep" / "missions_comparison.csv")
    assert list(frame["run"]) == ["city_a", "b"]
    assert frame["co2_g_per_km_diff_percent"].tolist() == pytest.approx([100 * (1 / 1.02 - 1)] * 2, abs=1e-6)
    assert (tmp_path / "rep" / "missions_comparison.md").read_text() == text
    assert (tmp_path / "rep" / "summary.csv").exists()


def test_compare_missions_runs_vectos_loading_when_none_of_ours_is_it(tmp_path):
    job = engineering_job(tmp_path / "job")
    ours = vrun.run_job(job, record_steps=False).summary
    results = synthetic_results(tmp_path / "results", ours)
    text = (results / "small job.vsum").read_text().splitlines()
    cells = text[1].split(",")
    cells[11] = "4000"  # VECTO's loading of the first run: 4000 kg instead of the job's 10000 kg
    write(results / "small job.vsum", "\n".join([text[0], ",".join(cells)] + text[2:]) + "\n")
    c = mission_compare.compare_missions(job, results)
    first = c.runs[0]
    assert first.run == "city_a_at_4000kg" and first.loading_kg == 4000
    assert any("run at VECTO's loading 4000.00 kg" in w for w in first.warnings)
    mine = c.job_run.summary.set_index("run")
    assert mine.loc["city_a_at_4000kg", "total_mass_kg"] == 7000 + 7500 + 4000
    # 6 t less to accelerate: less CO2 per km than the job's own run at 10000 kg.
    assert first.ours["co2_g_per_km"] < ours.set_index("run").loc["city_a", "co2_g_per_km"]
    assert c.not_in_vecto == ["city_a"]


def test_compare_missions_bad_vsum_is_one_line(tmp_path, capsys):
    job = engineering_job(tmp_path / "job")
    ours = vrun.run_job(job, record_steps=False).summary
    results = synthetic_results(tmp_path / "r1", ours, drop="time [s]")
    one_line_exit_2(["vecto", "compare", str(job), str(results), "--missions"], capsys,
                    "small job.vsum", "no column 'time [s]'")
    results = synthetic_results(tmp_path / "r2", ours)
    text = (results / "small job.vsum").read_text().replace("city a.vdri", "Coach.vdri")
    write(results / "small job.vsum", text)
    one_line_exit_2(["vecto", "compare", str(job), str(results), "--missions"], capsys,
                    "small job.vsum: row 2, column Cycle", "'Coach.vdri' is not a cycle of the job")
    results = synthetic_results(tmp_path / "r3", ours)
    text = (results / "small job.vsum").read_text().splitlines()
    cells = text[1].split(",")
    cells[9] = "lots"
    write(results / "small job.vsum", "\n".join([text[0], ",".join(cells)] + text[2:]) + "\n")
    one_line_exit_2(["vecto", "compare", str(job), str(results), "--missions"], capsys,
                    "small job.vsum: row 2, column CO2 [g/km]", "not a number: 'lots'")
    one_line_exit_2(["vecto", "compare", str(job), str(tmp_path / "absent"), "--missions"], capsys,
                    "absent", "results folder not found")


# ------------------------------------------------------------------ the shared reference jobs (VECTO's driver)

@pytest.fixture(scope="module")
def runs_40t():
    if not JOB_40T.exists():
        pytest.skip(f"VECTO reference data not found at {VECTO}")
    return vrun.run_job(JOB_40T, DECLARATION, record_steps=False)


@needs_driver
def test_40t_missions_from_the_job_alone_drive_the_whole_mission(runs_40t):
    table = runs_40t.summary.set_index("run")
    assert set(table["status"]) == {"Success"}
    # VECTO's driver covers the mission cycle's length (notes 1.10: LongHaul 108191 m, RegionalDelivery 25836 m).
    for name, row in table.iterrows():
        assert row["distance_km"] == pytest.approx(108.191 if name.startswith("LongHaul") else 25.836, abs=0.002)
    # Declaration aux power (notes 4.6: 4893.4 W on Long Haul) over the driving time.
    lh = table.loc["LongHaul_reference"]
    assert lh["eaux_kwh"] == pytest.approx(4.8934 * lh["time_s"] / 3600, rel=1e-3)
    # More payload, more CO2 per km, less per tonne-km.
    assert table.loc["LongHaul_empty", "co2_g_per_km"] < lh["co2_g_per_km"] < table.loc["LongHaul_full", "co2_g_per_km"]
    assert lh["co2_g_per_tkm"] > table.loc["LongHaul_full", "co2_g_per_tkm"]


@needs_reference
@needs_driver
def test_40t_missions_against_vecto_301_run_by_run():
    c = mission_compare.compare_missions(JOB_40T, RESULTS_40T_301, DECLARATION)
    assert c.vecto_version == "3.0.1" and len(c.runs) == 6 and not c.excluded and not c.not_in_vecto
    for r in c.runs:
        assert abs(r.difference_percent("distance_km")) <= 0.1, r
    # The targets with VECTO's driver and shift strategy (the default): CO2 within 1.0 % of
    # VECTO 3.0.1 on every run, mean absolute error <= 0.5 %, driving time within 1 % (measured
    # 0.164 % max, 0.123 % mean, time 0.658 % max; docs/vecto.md).
    assert c.max_absolute_error_percent() <= 1.0
    assert c.mean_absolute_error_percent() <= 0.5
    assert max(abs(r.difference_percent("time_s")) for r in c.runs) <= 1.0


@needs_reference
@needs_driver
def test_12t_missions_against_vecto_22_end_to_end():
    c = mission_compare.compare_missions(JOB_12T, RESULTS_12T_22, DECLARATION)
    assert c.vecto_version == "2.2" and len(c.runs) == 9 and not c.excluded
    # 2.2 caps the Long Haul reference load at the full payload: both rows are our full run, and our
    # (3.0.1, uncapped) reference run has no VECTO row.
    assert [r.run for r in c.runs[:3]] == ["LongHaul_empty", "LongHaul_full", "LongHaul_full"]
    assert c.not_in_vecto == ["LongHaul_reference"]
    for r in c.runs:
        # 2.2's per-metre mission cycles are 8-9 m shorter than 3.0.1's.
        assert abs(r.difference_percent("distance_km")) <= 0.1, r
        # 2.2's CO2 is 3.16 x FC-Final: ours on the same basis.
        assert r.ours["co2_g_per_km"] == pytest.approx(3.16 * r.ours["fc_final_g_per_km"], rel=1e-9)
    # Against VECTO 2.2 (not the model we follow: its own shifting and 1 Hz per-metre stepping):
    # measured 1.166 % mean with VECTO's 3.0.1 strategy (0.434 % with the HES rules); docs/vecto.md.
    assert c.mean_absolute_error_percent() <= 1.5
