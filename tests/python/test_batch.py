"""hes.batch / hes.sweep / hes batch: the same numbers as single runs on every backend, overrides
with their physical effect, failed runs as rows, Parquet streaming and resume."""
import json
import os
import shutil
import subprocess

import pandas as pd
import pytest

from conftest import assert_one_line_error

import hes
from hes import batch_runs

TRUCK = "vehicles/generic_medium_truck_6p3l.json"
CYCLE = "cycles/hes_demo_3phase.csv"


@pytest.fixture(scope="module")
def truck(repo):
    return str(repo / TRUCK)


@pytest.fixture(scope="module")
def cycle(repo):
    return str(repo / CYCLE)


def _same_as_single_run(row, result):
    assert row["status"] == "ok", row["error"]
    for key, value in result.summary.items():
        if isinstance(value, dict):
            for k, v in value.items():
                assert row[f"{key}.{k}"] == v, f"{key}.{k}"
        elif value is None:
            assert pd.isna(row[key])
        else:
            assert row[key] == value, key
    for phase, values in result.phases.items():
        assert row[f"{phase}.co2_g_per_km"] == values["co2_g_per_km"]
        assert row[f"{phase}.distance_km"] == values["distance_km"]
    assert row["mass_kg"] == result.document["vehicle"]["mass_kg"]


def test_rows_equal_single_runs_in_input_order(truck, cycle, data_dir):
    small = str(data_dir / "small_vehicle.json")
    runs = [{"vehicle": truck, "cycle": cycle, "payload_fraction": 0.0, "run_id": "t0"},
            {"vehicle": small, "cycle": cycle, "payload_fraction": 1.0},
            {"vehicle": truck, "cycle": cycle, "payload_fraction": 1.0},
            {"payload_fraction": 0.25, "passengers": 0}]  # embedded truck and cycle
    df = hes.batch(runs, workers=2)
    assert list(df["run_id"]) == ["t0", "1", "2", "3"]
    assert list(df["status"]) == ["ok"] * 4
    _same_as_single_run(df.iloc[0], hes.simulate(truck, cycle, payload_fraction=0.0, record_steps=False))
    _same_as_single_run(df.iloc[1], hes.simulate(small, cycle, payload_fraction=1.0, record_steps=False))
    _same_as_single_run(df.iloc[2], hes.simulate(truck, cycle, payload_fraction=1.0, record_steps=False))
    _same_as_single_run(df.iloc[3], hes.simulate(payload_fraction=0.25, passengers=0, record_steps=False))
    assert df.loc[1, "vehicle_name"] == "small test truck" and df.loc[1, "mass_kg"] == 6000 + 4000
    assert df.loc[0, "vehicle_sha256"] == df.loc[2, "vehicle_sha256"] != df.loc[1, "vehicle_sha256"]


def test_overrides_have_their_physical_effect(truck):
    """The speed trace is imposed, so without the crosswind correction (which is not linear in
    CdA) the air-drag energy is proportional to CdA and the rolling energy to the rolling
    resistance coefficient."""
    spec = json.loads(open(truck).read())
    spec["vehicle"]["crosswind_correction"] = "none"
    df = hes.sweep(spec, None, {"cda_m2": [5.0, 5.5, 5.0, 5.0],
                                 "rolling_resistance_coefficient": [0.008, 0.008, 0.0096, 0.008],
                                 "final_drive_ratio": [3.7, 3.7, 3.7, 4.1]})
    assert (df["status"] == "ok").all()
    base, cda, rrc, axle = (df.iloc[i] for i in range(4))
    assert cda["energy_kwh.air_drag"] / base["energy_kwh.air_drag"] == pytest.approx(1.1, rel=1e-12)
    assert cda["energy_kwh.rolling_resistance"] == pytest.approx(base["energy_kwh.rolling_resistance"], rel=1e-12)
    assert rrc["energy_kwh.rolling_resistance"] / base["energy_kwh.rolling_resistance"] == pytest.approx(1.2, rel=1e-12)
    assert cda["co2_g_per_km"] > base["co2_g_per_km"] and rrc["co2_g_per_km"] > base["co2_g_per_km"]
    assert axle["co2_g_per_km"] != base["co2_g_per_km"]
    # The same as a single run of the edited vehicle file.
    spec["vehicle"]["cda_m2"] = 5.5
    _same_as_single_run(cda, hes.simulate(spec, record_steps=False))
    spec["vehicle"]["cda_m2"] = 5.0
    spec["final_drive"]["ratio"] = 4.1
    _same_as_single_run(axle, hes.simulate(spec, record_steps=False))


def test_failed_runs_are_rows_and_the_batch_goes_on(truck, data_dir, tmp_path):
    bad_vehicle = str(data_dir / "bad" / "vehicle.curb_mass_kg__negative.json")
    runs = [{"payload_fraction": 0.5},
            {"vehicle": str(tmp_path / "missing.json")},
            {"payload_fraction": 1.5},
            {"vehicle": bad_vehicle},
            {"vehicle": truck, "cda_m2": -1.0},
            {"cycle": str(data_dir / "bad" / "cycle.speed_kmh__negative.csv")},
            {"passengers": -2},
            {"payload_fraction": 1.0}]
    df = hes.batch(runs, workers=2)
    assert list(df["status"]) == ["ok", "error", "error", "error", "error", "error", "error", "ok"]
    errors = df["error"].tolist()
    assert "missing.json" in errors[1] and errors[1].startswith("vehicle file:")
    assert errors[2].startswith("payload_fraction:")
    assert errors[3].startswith("vehicle.curb_mass_kg:")
    assert errors[4].startswith("cda_m2:")
    assert errors[5].startswith("cycle")
    assert errors[6].startswith("passengers:")
    assert all("\n" not in e for e in errors[1:7])
    assert df["co2_g_per_km"].isna().tolist() == [False, True, True, True, True, True, True, False]


def test_malformed_runs_raise_naming_the_field():
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"payload_fraction": 0.5}, {"cdA": 5.0}])
    assert e.value.field == "runs[1].cdA"
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"payload_fraction": "half"}])
    assert e.value.field == "runs[0].payload_fraction"
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"passengers": 2.5}])
    assert e.value.field == "runs[0].passengers"
    with pytest.raises(hes.InputError) as e:
        hes.batch([{}], backend="gpu")
    assert e.value.field == "backend"
    with pytest.raises(hes.InputError):
        hes.batch({"payload_fraction": 0.5})


def _with_axles(data_dir):
    spec = json.loads((data_dir / "small_vehicle.json").read_text())
    spec["vehicle"]["axles"] = [{"rrc_iso": 0.006, "fz_iso_n": 30000, "tyres": 2, "load_share": 0.4},
                                {"rrc_iso": 0.006, "fz_iso_n": 30000, "tyres": 4, "load_share": 0.6}]
    return spec


def test_each_distinct_vehicle_is_parsed_and_prepared_once(truck, data_dir, monkeypatch):
    loads, prepares = [], []
    real_load, real_prepare = hes._core.load_vehicle_json, hes._core.prepare

    def counting_load(text):
        loads.append(len(text))
        return real_load(text)

    def counting_prepare(*args):
        prepares.append(args[3])  # the model preset
        return real_prepare(*args)

    monkeypatch.setattr(batch_runs._core, "load_vehicle_json", counting_load)
    monkeypatch.setattr(batch_runs._core, "prepare", counting_prepare)
    runs = [{"vehicle": truck, "payload_fraction": p / 10, "cda_m2": cda} for p in range(6) for cda in (4.5, 5.0, 5.5)]
    runs += [{"payload_fraction": p / 10} for p in range(6)]  # the embedded vehicle: the same text as the file
    axles = _with_axles(data_dir)
    runs += [{"vehicle": axles, "model": model, "final_drive_ratio": r} for model in ("paper", "vecto") for r in (3.5, 3.9)]
    df = hes.batch(runs, workers=2, chunk_size=4)
    assert (df["status"] == "ok").all() and len(df) == 28
    # Vehicles are known by content: the truck (file and embedded), the vehicle with axles under
    # two presets; the overrides and loadings are variants of the prepared vehicles.
    assert df["vehicle_sha256"][0] == df["vehicle_sha256"][18]
    assert len(prepares) == 3 and sorted(prepares) == ["paper", "paper", "vecto"]
    assert len(loads) == 2


def test_serial_threads_processes_and_dask_give_the_same_numbers(truck):
    pytest.importorskip("distributed")
    runs = [{"vehicle": truck, "payload_fraction": (i % 11) / 10, "cda_m2": 4.5 + (i % 5) * 0.25, "run_id": f"r{i}"}
            for i in range(48)] + [{"vehicle": "no-such-file.json"}, {"payload_fraction": 2}]
    serial = hes.batch(runs, workers=1)
    assert (serial["status"] == "ok").sum() == 48
    pd.testing.assert_frame_equal(hes.batch(runs, workers=2, chunk_size=3), serial)
    pd.testing.assert_frame_equal(hes.batch(runs, workers=2, backend="processes"), serial)
    pd.testing.assert_frame_equal(hes.batch(runs, workers=2, backend="dask"), serial)  # its own LocalCluster


def test_dask_on_a_given_scheduler_address():
    distributed = pytest.importorskip("distributed")
    runs = [{"payload_fraction": p / 4} for p in range(5)]
    serial = hes.batch(runs, workers=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        pd.testing.assert_frame_equal(hes.batch(runs, backend="dask", scheduler=cluster.scheduler_address), serial)
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), pytest.raises(hes.InputError) as e:
        hes.batch(runs, backend="dask", scheduler="tcp://127.0.0.1:1")
    assert e.value.field == "scheduler"


def test_parquet_streaming_and_resume(truck, tmp_path):
    pytest.importorskip("pyarrow")
    out = tmp_path / "results.parquet"
    runs = [{"vehicle": truck, "payload_fraction": p / 5, "run_id": f"p{p}"} for p in range(6)] + [{"vehicle": "nope.json"}]
    fresh = hes.batch(runs, workers=2)
    first = hes.batch(runs[:3], out=out, workers=2)
    assert first.attrs == {"runs_simulated": 3, "runs_reused": 0, "runs_refused_strict": 0}
    pd.testing.assert_frame_equal(pd.read_parquet(out), first)
    again = hes.batch(runs, out=out, workers=2)
    assert again.attrs == {"runs_simulated": 3, "runs_reused": 3, "runs_refused_strict": 0}  # the failed run is tried again, not reused
    pd.testing.assert_frame_equal(again, fresh)
    pd.testing.assert_frame_equal(pd.read_parquet(out), fresh)
    assert not os.path.exists(str(out) + ".parts")
    # An interrupted batch leaves complete part files behind; they count as done.
    parts = tmp_path / "results.parquet.parts"
    parts.mkdir()
    shutil.move(str(out), parts / "part-0.parquet")
    resumed = hes.batch(runs, out=out)
    assert resumed.attrs["runs_reused"] == 6
    pd.testing.assert_frame_equal(resumed, fresh)
    # run_id is a label, not part of the run: renamed runs are still done. A changed input is not.
    renamed = hes.batch([dict(r, run_id=f"x{i}") for i, r in enumerate(runs[:6])], out=out)
    assert renamed.attrs["runs_reused"] == 6 and renamed["run_id"].tolist()[0] == "x0"
    changed = hes.batch([dict(runs[0], cda_m2=5.1)], out=out)
    assert changed.attrs["runs_reused"] == 0
    (tmp_path / "bad.parquet").write_text("not parquet")
    with pytest.raises(hes.InputError) as e:
        hes.batch(runs[:1], out=tmp_path / "bad.parquet")
    assert e.value.field == "out"


def test_sweep_tables():
    grid = hes.sweep(None, None, {"payload_fraction": [0.0, 1.0], "cda_m2": [4.5, 5.0, 5.5]}, product=True, workers=2)
    assert len(grid) == 6
    assert grid["payload_fraction"].tolist() == [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    assert grid["cda_m2"].tolist() == [4.5, 5.0, 5.5] * 2
    assert grid["co2_g_per_km"].is_monotonic_increasing  # more drag, then more mass
    frame = hes.sweep(None, None, pd.DataFrame({"payload_fraction": [0.0, 1.0]}))
    assert frame["co2_g_per_km"].tolist() == grid["co2_g_per_km"].iloc[[1, 4]].tolist()
    with pytest.raises(hes.InputError) as e:
        hes.sweep(None, None, {"payload_fraction": [0.0, 1.0], "cda_m2": [4.5]})
    assert "product=True" in e.value.reason
    with pytest.raises(hes.InputError):
        hes.sweep(None, None, [{"vehicle": "x.json"}])


def test_progress_bar_only_when_asked_or_long_on_a_terminal(capsys):
    hes.batch([{}] * 3, workers=1)
    assert capsys.readouterr().err == ""  # short, and not a terminal
    pytest.importorskip("tqdm")
    hes.batch([{}] * 3, workers=1, progress=True)
    assert "3/3" in capsys.readouterr().err


def test_hes_batch_command(hes_command, truck, tmp_path):
    pytest.importorskip("pyarrow")
    (tmp_path / "runs.csv").write_text(
        "# two good runs and one failing\n"
        f"run_id,vehicle,payload_fraction,cda_m2\nfull,{truck},1.0,\nlight,,0.1,5.5\nlost,missing.json,,\n")
    out = tmp_path / "out"
    done = subprocess.run([hes_command, "batch", str(tmp_path / "runs.csv"), "--out", str(out), "--workers", "2"],
                          capture_output=True, text=True)
    assert done.returncode == 1, done.stderr  # one run failed
    assert "run lost: vehicle file: cannot open" in done.stderr and str(tmp_path / "missing.json") in done.stderr
    assert "3 runs: 2 ok, 1 failed" in done.stdout
    csv = pd.read_csv(out / "results.csv")
    parquet = pd.read_parquet(out / "results.parquet")
    assert csv["run_id"].tolist() == ["full", "light", "lost"]
    assert csv["co2_g_per_km"][0] == pytest.approx(hes.simulate(truck, payload_fraction=1.0).summary["co2_g_per_km"], rel=1e-14)
    spec = json.loads(hes.default_vehicle_text())
    spec["vehicle"]["cda_m2"] = 5.5
    assert parquet["co2_g_per_km"][1] == hes.simulate(spec, payload_fraction=0.1, record_steps=False).summary["co2_g_per_km"]
    again = subprocess.run([hes_command, "batch", str(tmp_path / "runs.csv"), "--out", str(out)], capture_output=True, text=True)
    assert "0 simulated, 2 taken from the earlier results" in again.stdout  # the missing file fails again


@pytest.mark.parametrize("content, where", [
    ("run_id,payload_fraction\na,0.5\nb,heavy\n", "row 2 (line 3) payload_fraction"),
    ("run_id,cdA\na,5\n", "line 1 column 'cdA'"),
    ("run_id,passengers\na,1,2\n", "row 1 (line 2)"),
    ("# only a comment\n", "no header row"),
])
def test_hes_batch_bad_runs_file_is_one_line(hes_command, tmp_path, content, where):
    path = tmp_path / "runs.csv"
    path.write_text(content)
    done = subprocess.run([hes_command, "batch", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert_one_line_error(done, path, where)
    assert not (tmp_path / "out" / "results.parquet").exists()


def test_an_interrupted_batch_keeps_what_finished(tmp_path, monkeypatch):
    pytest.importorskip("pyarrow")
    out = tmp_path / "results.parquet"
    runs = [{"payload_fraction": p / 10} for p in range(10)]
    real, calls = batch_runs.run_chunk, []

    def interrupted(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(batch_runs, "run_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        hes.batch(runs, workers=1, chunk_size=2, out=out)
    assert not out.exists() and len(list((tmp_path / "results.parquet.parts").glob("*.parquet"))) == 1
    monkeypatch.setattr(batch_runs, "run_chunk", real)
    resumed = hes.batch(runs, workers=1, out=out)
    assert resumed.attrs == {"runs_simulated": 6, "runs_reused": 4, "runs_refused_strict": 0}
    pd.testing.assert_frame_equal(resumed, hes.batch(runs, workers=2))


def test_rolling_resistance_override_refused_where_the_axles_decide(data_dir):
    """Under the vecto preset a vehicle with per-axle tyre data takes its rolling resistance from
    the axles; an override of the coefficient would silently do nothing, so it fails the run."""
    spec = _with_axles(data_dir)
    df = hes.batch([{"vehicle": spec, "model": "vecto", "rolling_resistance_coefficient": 0.009},
                    {"vehicle": spec, "model": "vecto"},
                    {"vehicle": spec, "model": "paper", "rolling_resistance_coefficient": 0.009}], workers=1)
    assert df["status"].tolist() == ["error", "ok", "ok"]
    assert df["error"][0].startswith("rolling_resistance_coefficient:") and "vehicle.axles" in df["error"][0]


def test_the_example_runs_file(repo):
    """examples/batch/runs.csv (docs/batch.md) runs whole, and each change moves CO2 the physical way."""
    from hes import batch_cli

    path = repo / "examples" / "batch" / "runs.csv"
    df = hes.batch(batch_cli.read_runs_csv(str(path)), base_dir=str(path.parent)).set_index("run_id")
    assert (df["status"] == "ok").all(), df["error"].dropna().tolist()
    co2 = df["co2_g_per_km"]
    assert co2["truck-empty"] < co2["truck-half"] < co2["truck-full"]
    assert co2["truck-half-cda-10pct"] < co2["truck-half"] and co2["truck-half-low-rr"] < co2["truck-half"]
    assert df.loc["truck-half-low-rr", "energy_kwh.rolling_resistance"] == pytest.approx(
        df.loc["truck-half", "energy_kwh.rolling_resistance"] * 0.0065 / 0.008, rel=1e-12)
    assert df.loc["small-truck-half", "vehicle_name"] == "small test truck"


def test_the_numeric_table_gives_the_frame_the_json_documents_gave(repo, truck, data_dir, monkeypatch):
    """The core's summary table and its summary.json documents are two writers of one field
    table: the batch's frame must be the same from either, bit for bit, with failed runs, phases,
    cycles without phases, CNG and diesel (each with its own NaN fields) and no payload (no
    g/tkm)."""
    import numpy as np

    cng = str(repo / "vehicles" / "fleet" / "city_bus_cng_11p7l.json")
    small = str(data_dir / "small_vehicle.json")
    demo = pd.read_csv(repo / CYCLE, comment="#")
    two_phase = demo.assign(phase=np.where(demo["time_s"] < 1000, "rural", "urban"))  # phases in another order
    no_phase = demo.drop(columns=["phase"]) if "phase" in demo else demo
    runs = [{"payload_fraction": 0.5},
            {"vehicle": cng, "passengers": 20},
            {"vehicle": truck, "payload_fraction": 0.0},  # co2_g_per_tkm is null
            {"vehicle": truck, "cda_m2": 50.0},  # the core rejects it: a row of its own
            {"vehicle": truck, "cycle": two_phase, "payload_fraction": 1.0},
            {"vehicle": truck, "cycle": no_phase, "cda_m2": 4.5},
            {"vehicle": small, "cycle": two_phase, "final_drive_ratio": 4.1},
            {"payload_fraction": 1.5},
            {"vehicle": truck, "cycle": two_phase, "rolling_resistance_coefficient": 0.006},
            {"vehicle": cng, "cycle": no_phase}]
    for chunk_size in (None, 1, 4):
        table = hes.batch(runs, workers=2, chunk_size=chunk_size)
        monkeypatch.setattr(batch_runs, "_SUMMARY_PATH", "json")
        documents = hes.batch(runs, workers=2, chunk_size=chunk_size)
        monkeypatch.setattr(batch_runs, "_SUMMARY_PATH", "table")
        pd.testing.assert_frame_equal(table, documents, check_exact=True)
        for column in table.columns:
            if table[column].dtype == np.float64:  # bit for bit, -0.0 and all
                a, b = table[column].to_numpy(), documents[column].to_numpy()
                assert np.array_equal(np.isnan(a), np.isnan(b)), column
                assert (a.view(np.int64)[~np.isnan(a)] == b.view(np.int64)[~np.isnan(b)]).all(), column
    assert table["status"].tolist() == ["ok"] * 3 + ["error"] + ["ok"] * 3 + ["error"] + ["ok"] * 2
    assert table["error"][3].startswith("cda_m2:")
    assert table["fuel_l_per_100km"].isna().tolist() == [False, True, False, True, False, False, False, True, False, True]
    assert table["fuel_nm3_per_100km"].notna().tolist() == [False, True] + [False] * 7 + [True]
    assert pd.isna(table["co2_g_per_tkm"][2]) and table["co2_g_per_tkm"][0] > 0
    assert pd.isna(table["urban.co2_g_per_km"][5]) and table["urban.co2_g_per_km"][4] > 0
    assert pd.isna(table["motorway.co2_g_per_km"][4]) and table["motorway.co2_g_per_km"][0] > 0


def test_summary_table_columns_are_the_documents_numbers(truck, cycle):
    """summary_table's columns are the flattened numbers of summary.json, generated from the
    same field table; a phase the run's cycle lacks is NaN."""
    import numpy as np

    prepared = hes._core.prepare(hes._core.load_vehicle_json(open(truck).read()), ("vehicle", truck, "x"))
    three = hes._core.parse_cycle_csv(open(cycle).read(), "cycle")
    flat = hes._core.parse_cycle_csv("time_s,speed_kmh\n0,0\n1,5\n2,10\n3,10\n", "cycle")
    columns, values = prepared.summary_table([three, flat], [{}, {"payload_fraction": 1.0}])
    assert values.shape == (2, len(columns)) and values.dtype == np.float64
    document = json.loads(prepared.run(three, ("cycle", cycle, "y"), {}, False).summary_json())
    names, numbers, texts, warnings = batch_runs.flatten_document(document)
    assert warnings == document["warnings"] == []
    assert len(set(columns)) == len(columns) and set(names) <= set(columns)
    for name, number in zip(names, numbers):
        got = values[0, columns.index(name)]
        assert (np.isnan(got) and number is None) or got == number, name
    assert texts == (prepared.vehicle_name, prepared.fuel)
    phase_columns = [c for c in columns if "." in c and c.split(".")[0] in three.phase_names]
    assert phase_columns and np.isnan(values[1, [columns.index(c) for c in phase_columns]]).all()
    assert values[1, columns.index("steps")] == 4 - 1 and values[1, columns.index("payload_kg")] > values[0, columns.index("payload_kg")]


# --- warnings and strict (docs/robustness.md rule 9, as every other front end) --------------------

def test_batch_warnings_are_each_runs_warnings_and_strict_fails_those_runs(data_dir, repo):
    """Each row's `warnings` is what hes.simulate gives the same run (the vehicle with the run's
    variant: the final drive changes the imposed gears' engine speed); strict=True fails exactly
    the runs with warnings, with hes.simulate(strict=True)'s message, and keeps the others."""
    gear_1 = data_dir / "warn" / "cycle.gear__gear_1_at_80_kmh.csv"
    idle = data_dir / "warn" / "cycle.speed_kmh__idle_only.csv"
    runs = [{"run_id": "clean"},
            {"run_id": "gear", "cycle": str(gear_1)},
            {"run_id": "idle", "cycle": str(idle), "payload_fraction": 0.5},
            {"run_id": "gear_fd", "cycle": str(gear_1), "final_drive_ratio": 2.0},
            {"run_id": "lost", "vehicle": "missing.json"}]
    df = hes.batch(runs, workers=2)
    assert df["status"].tolist() == ["ok"] * 4 + ["error"]
    expected = [hes.simulate(record_steps=False).warnings,
                hes.simulate(cycle=gear_1, record_steps=False).warnings,
                hes.simulate(cycle=idle, payload_fraction=0.5, record_steps=False).warnings,
                hes.prepare().simulate(gear_1, final_drive_ratio=2.0, record_steps=False).warnings]
    assert df["warnings"].tolist() == expected + [None]
    assert expected[0] == [] and expected[1] and expected[2] and expected[1] != expected[3]
    assert expected[1][0].startswith("cycle.gear: the imposed gears turn the engine beyond its full-load curve")
    assert df.attrs["runs_refused_strict"] == 0

    strict = hes.batch(runs, workers=2, strict=True)
    assert strict["status"].tolist() == ["ok", "error", "error", "error", "error"]
    assert strict.attrs["runs_refused_strict"] == 3
    for i, kwargs in ((1, {"cycle": gear_1}), (2, {"cycle": idle, "payload_fraction": 0.5})):
        with pytest.raises(hes.InputError) as e:
            hes.simulate(record_steps=False, strict=True, **kwargs)
        assert strict["error"][i] == str(e.value) and str(e.value).endswith("[strict]")
        assert pd.isna(strict["co2_g"][i]) and strict["warnings"][i] is None
    assert strict["co2_g"][0] == df["co2_g"][0] and strict["warnings"][0] == []
    with pytest.raises(hes.InputError) as e:
        hes.batch(runs, strict="yes")
    assert e.value.field == "strict"


def test_batch_warnings_survive_parquet_and_resume(data_dir, tmp_path):
    pytest.importorskip("pyarrow")
    gear_1 = str(data_dir / "warn" / "cycle.gear__gear_1_at_80_kmh.csv")
    runs = [{"run_id": "clean"}, {"run_id": "gear", "cycle": gear_1}]
    out = tmp_path / "results.parquet"
    first = hes.batch(runs, out=out)
    stored = pd.read_parquet(out)
    assert [list(w) for w in stored["warnings"]] == first["warnings"].tolist()
    again = hes.batch(runs, out=out)
    assert again.attrs["runs_reused"] == 2 and again["warnings"].tolist() == first["warnings"].tolist()
    # Stored runs are judged by strict too, without running again.
    strict = hes.batch(runs, out=out, strict=True)
    assert strict.attrs["runs_reused"] == 2 and strict["status"].tolist() == ["ok", "error"]
    # A results file of a batch that kept no warnings: its runs are run again, not taken warning-less.
    stored.drop(columns=["warnings"]).to_parquet(out)
    old = hes.batch(runs, out=out)
    assert old.attrs["runs_reused"] == 0 and old["warnings"].tolist() == first["warnings"].tolist()


def test_hes_batch_prints_warnings_and_strict_exits_2(hes_command, data_dir, tmp_path):
    pytest.importorskip("pyarrow")
    gear_1 = data_dir / "warn" / "cycle.gear__gear_1_at_80_kmh.csv"
    (tmp_path / "runs.csv").write_text(f"run_id,cycle\nclean,\ngear,{gear_1}\n")
    expected = hes.simulate(cycle=gear_1, record_steps=False).warnings
    out = tmp_path / "out"
    done = subprocess.run([hes_command, "batch", str(tmp_path / "runs.csv"), "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stderr.splitlines() == [f"hes batch: run gear: warning: {w}" for w in expected]
    csv = pd.read_csv(out / "results.csv")
    assert [json.loads(w) for w in csv["warnings"]] == [[], expected]
    strict = subprocess.run([hes_command, "batch", str(tmp_path / "runs.csv"), "--out", str(out), "--strict",
                             "--no-progress"], capture_output=True, text=True)
    assert strict.returncode == 2, strict.stderr
    lines = strict.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hes batch: run gear: cycle.gear: ") and lines[0].endswith("[strict]")
    csv = pd.read_csv(out / "results.csv")
    assert csv["status"].tolist() == ["ok", "error"] and pd.isna(csv["warnings"][1])


def test_a_row_object_given_several_times_gives_the_rows_of_distinct_equal_rows():
    # hes.batch checks and resolves a row object once however often it is given ([run] * n);
    # the rows (run ids, errors, keys, numbers) must be those of distinct, equal rows.
    bad, ok = {"payload_fraction": 2}, {"payload_fraction": 0.3}
    shared = hes.batch([bad, ok, bad, ok, {}], workers=2, progress=False)
    distinct = hes.batch([{"payload_fraction": 2}, {"payload_fraction": 0.3}, {"payload_fraction": 2},
                          {"payload_fraction": 0.3}, {}], workers=1, progress=False)
    pd.testing.assert_frame_equal(shared, distinct)
    assert list(shared["run_id"]) == ["0", "1", "2", "3", "4"]
    assert list(shared["status"]) == ["error", "ok", "error", "ok", "ok"]
    assert shared["error"][2] == "payload_fraction: must lie in [0, 1], got 2"
    assert shared["co2_g_per_km"][1] == shared["co2_g_per_km"][3] != shared["co2_g_per_km"][4]


def test_batch_refuses_what_hes_simulate_refuses(tmp_path):
    # The same inputs through hes.batch and hes.simulate: files that are not UTF-8 and a NaN
    # loading in a run dict (not "not given": that would run the file's loading without a word)
    # are error rows with hes.simulate's message; a NaN in a DataFrame's cell is an empty cell.
    text = hes.api.default_vehicle_text()
    latin1 = tmp_path / "latin1.json"
    latin1.write_bytes(text.replace('"name": "', '"name": "\xe9', 1).encode("latin-1"))
    cycle = tmp_path / "latin1.csv"
    cycle.write_bytes(hes.api.default_cycle_text().replace("urban", "urb\xe9", 1).encode("latin-1"))
    runs = [{"vehicle": str(latin1)}, {"cycle": str(cycle)}, {"payload_fraction": float("nan")}]
    df = hes.batch(runs, workers=1)
    assert list(df["status"]) == ["error"] * 3, df["error"].tolist()
    for run, error in zip(runs, df["error"]):
        with pytest.raises(hes.InputError) as e:
            hes.simulate(**run)
        assert error == f"{e.value.field}: {e.value.reason}"
    with pytest.raises(hes.InputError) as e:  # a passenger count that is not whole: the batch's shape check
        hes.batch([{"passengers": 1}, {"passengers": float("nan")}])
    assert e.value.field == "runs[1].passengers"
    frame = hes.batch(pd.DataFrame({"payload_fraction": [0.5, float("nan")]}), workers=1)
    assert list(frame["status"]) == ["ok", "ok"]
    assert frame["co2_g_per_km"][1] == hes.simulate(record_steps=False).summary["co2_g_per_km"]
    # pandas' own missing values in nullable columns are empty cells too.
    frame = hes.batch(pd.DataFrame({"run_id": pd.array(["a", None], dtype="string"),
                                    "passengers": pd.array([3, None], dtype="Int64")}), workers=1)
    assert list(frame["run_id"]) == ["a", "1"] and list(frame["status"]) == ["ok", "ok"]
    assert frame["passengers"][0] == 3 and pd.isna(frame["passengers"][1])


def test_a_run_id_labels_one_row():
    # Two rows with one run_id would make the results ambiguous: refused before anything runs,
    # naming the run_id and both rows, from a list or a DataFrame; a row without run_id is
    # labelled by its index, so a given run_id "1" and an unlabelled second row meet too.
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"run_id": "a"}, {"run_id": "b"}, {"run_id": "a", "payload_fraction": 0.5}])
    assert e.value.field == "runs[2].run_id"
    assert e.value.reason.startswith('"a" is already the run_id of runs[0]')
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"run_id": "x"}] * 2)
    assert e.value.field == "runs[1].run_id"
    with pytest.raises(hes.InputError) as e:
        hes.batch(pd.DataFrame({"run_id": ["p", "q", "q"], "payload_fraction": [0.1, 0.2, 0.3]}))
    assert e.value.field == "runs[2].run_id" and "runs[1]" in e.value.reason
    with pytest.raises(hes.InputError) as e:
        hes.batch([{"run_id": "1"}, {}])
    assert e.value.field == "runs[1].run_id" and "labelled by its index" in e.value.reason
    with pytest.raises(hes.InputError) as e:
        hes.sweep(None, None, {"run_id": ["s", "s"], "payload_fraction": [0.0, 1.0]})
    assert e.value.field == "runs[1].run_id"
    # Distinct labels (given or by index) run as before.
    df = hes.batch([{"run_id": "a"}, {}, {"run_id": "b"}], workers=1)
    assert df["run_id"].tolist() == ["a", "1", "b"] and (df["status"] == "ok").all()


def test_hes_batch_refuses_a_run_id_given_twice(hes_command, tmp_path):
    path = tmp_path / "runs.csv"
    path.write_text("run_id,payload_fraction\n# a comment line\nlight,0.1\nfull,1.0\nlight,0.5\n")
    done = subprocess.run([hes_command, "batch", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert_one_line_error(done, path, 'row 3 (line 5) run_id: "light" is already the run_id of row 1 (line 3)')
    assert not (tmp_path / "out" / "results.parquet").exists()


def test_run_key_is_the_digest_of_the_specs_canonical_json():
    # run_key writes the spec's JSON itself (a sweep hashes one per run): it must be the text
    # json.dumps(sort_keys=True, separators=(",", ":")) gives, or stored results stop matching.
    import hashlib

    def reference(vsha, csha, pf, pax, model, overrides):
        canonical = json.dumps({"hes": hes._core.version(), "vehicle": vsha, "cycle": csha, "payload_fraction": pf,
                                "passengers": pax, "model": model, "overrides": [[k, v] for k, v in overrides]},
                               sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()[:32]

    vsha, csha = hashlib.sha256(b"v").hexdigest(), hashlib.sha256(b"c").hexdigest()
    cases = [(None, None, "paper", ()), (0.5, None, "vecto", (("cda_m2", 5.0),)), (0.0, 3, 'odd "name"\\u00e9', ()),
             (1e-300, 1000, "paper", (("cda_m2", 0.1 + 0.2), ("rolling_resistance_coefficient", 1e22),
                                         ("final_drive_ratio", float("nan")))),
             (-0.0, 0, "paper", (("final_drive_ratio", float("inf")),)), (1 / 3, None, "", (("cda_m2", 5e-324),))]
    for pf, pax, model, overrides in cases:
        assert batch_runs._run_key(vsha, csha, pf, pax, model, overrides) == reference(vsha, csha, pf, pax, model, overrides)


def test_more_local_workers_than_four_per_core_are_refused_before_any_run(tmp_path, hes_command):
    # 100000 workers once meant as many threads or processes (a LocalCluster of 100000 workers).
    from hes import batch_runs

    cores = batch_runs._default_workers()
    too_many = batch_runs.MAX_WORKERS_PER_CORE * cores + 1
    for backend in ("threads", "processes", "dask"):
        with pytest.raises(hes.InputError) as e:
            hes.batch([{}], workers=too_many, backend=backend)
        assert e.value.field == "workers" and f"at most {too_many - 1}" in e.value.reason
    assert len(hes.batch([{}], workers=too_many - 1)) == 1
    runs = tmp_path / "runs.csv"
    runs.write_text("run_id\na\n")
    done = subprocess.run([hes_command, "batch", runs, "--out", tmp_path / "o", "--workers", str(10**5)],
                          capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "local workers" in done.stderr, done.stderr


def test_the_bounded_caches_drop_the_oldest_and_stay_bounded_under_threads():
    from concurrent.futures import ThreadPoolExecutor

    from hes import api

    cache = {}
    for k in range(5):
        api._bounded_put(cache, k, k, 3)
    assert list(cache) == [2, 3, 4]
    api._bounded_put(cache, 3, "again", 3)  # a key already there is replaced, nothing dropped
    assert cache == {2: 2, 3: "again", 4: 4}
    shared = {}
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(lambda t: [api._bounded_put(shared, (t, i), i, 16) for i in range(20000)], range(8)))
    assert len(shared) == 16
