"""Regression tests of a second adversarial pass (helper adv9): inputs the corpus and the other
robustness tests did not hold, each of which once ended in an internal error, a NaN or inf in a
result, a hang, a misleading message or a lost file."""
import json
import math
import os
import subprocess

import pytest

import hes
from hes import batch_cli, fleet, outputs, validation, weighting

from conftest import REPO

SMALL = REPO / "tests" / "data" / "small_vehicle.json"
BOM = b"\xef\xbb\xbf"


def run(command, *args, timeout=120):
    return subprocess.run([str(command), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def one_line(p, code, prog, text):
    assert p.returncode == code, (p.returncode, p.stderr)
    lines = [line for line in p.stderr.strip().splitlines() if ": warning: " not in line]
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: ") and text in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    return lines[0]


# --------------------------------------------------------------- a UTF-8 byte-order mark

def test_certify_reads_a_vehicle_file_with_a_byte_order_mark(tmp_path, hes_command):
    # hes run, hes_cli and hes.simulate read it; hes certify failed with exit 3 (an internal
    # JSONDecodeError: "Unexpected UTF-8 BOM").
    vehicle = tmp_path / "bom.json"
    vehicle.write_bytes(BOM + SMALL.read_bytes())
    cert = hes.certify(vehicle)
    assert cert.weighted["co2_g_per_km"] == hes.certify(SMALL).weighted["co2_g_per_km"]
    p = run(hes_command, "certify", vehicle, "--quiet", "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    assert json.loads((tmp_path / "o" / "certificate.json").read_text())["weighted"]["co2_g_per_km"] > 0


def test_csv_inputs_with_a_byte_order_mark_are_read(tmp_path):
    # Excel's "CSV UTF-8" starts with a BOM: the cycle and VECTO readers allowed it, while the runs
    # file of hes batch, the cases file of hes validate and the fleet and statistics files of hes
    # fleet took it as part of the first column's name ("type: column missing").
    runs = tmp_path / "runs.csv"
    runs.write_bytes(BOM + f"run_id,vehicle,payload_fraction\na,{SMALL},0.5\n".encode())
    assert batch_cli.read_runs_csv(str(runs))[0]["run_id"] == "a"
    cases = tmp_path / "cases.csv"
    cases.write_bytes(BOM + f"# a note\nid,vehicle,measured_co2_g_per_km\nc1,{SMALL},600\n".encode())
    rows, notes, _ = validation._read_cases_file(str(cases))
    assert rows[0]["id"] == "c1" and notes == ["a note"]
    cases.write_bytes(BOM + json.dumps([{"id": "c1", "vehicle": str(SMALL), "measured_co2_g_per_km": 600}]).encode())
    assert validation._read_cases_file(str(cases))[0][0]["id"] == "c1"
    table = tmp_path / "fleet.csv"
    table.write_bytes(BOM + f"type,vehicle,share\ntractor,{SMALL},1\n".encode())
    assert list(fleet.read_fleet(table)["type"]) == ["tractor"]
    vkt = tmp_path / "vkt.csv"
    vkt.write_bytes(BOM + b"year,vkt_type,vkt_km_per_day\n2020,tractor,300\n")
    assert list(fleet._read_table(vkt, "vkt", ("year", "vkt_type", "vkt_km_per_day"), ("vkt_km_per_day",))["year"]) == [2020]


def test_hes_batch_reads_a_runs_file_with_a_byte_order_mark(tmp_path, hes_command):
    runs = tmp_path / "runs.csv"
    runs.write_bytes(BOM + f"run_id,vehicle\na,{SMALL}\n".encode())
    p = run(hes_command, "batch", runs, "--out", tmp_path / "o", "--no-progress", "--workers", "1")
    assert p.returncode == 0, p.stderr  # was: unknown column '\ufeffrun_id'
    assert (tmp_path / "o" / "results.csv").is_file()


# --------------------------------------------------------------- the runs file is read as every input

def test_a_runs_file_that_is_a_pipe_or_endless_is_refused_not_waited_for(tmp_path, hes_command):
    # read_runs_csv used open(): a FIFO without a writer hung hes batch for ever, and /dev/zero
    # filled the memory (a MemoryError traceback). It now reads through hes.simulate's reader.
    os.mkfifo(tmp_path / "runs.csv")
    one_line(run(hes_command, "batch", tmp_path / "runs.csv", "--out", tmp_path / "o", timeout=60), 2, "hes",
             "runs.csv: has no header row")
    one_line(run(hes_command, "batch", "/dev/zero", "--out", tmp_path / "o", timeout=60), 2, "hes",
             'runs file: "/dev/zero" is larger than the input limit of 64 MiB')
    one_line(run(hes_command, "batch", tmp_path, "--out", tmp_path / "o"), 2, "hes", f'runs file: "{tmp_path}" is a directory')
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------- certification weights

@pytest.mark.parametrize("factors, weight", [("1e308:1e308:1e308", "urban"), ("1:1e306:1", "rural"),
                                             ("5e-324:0:0", "urban"), ("1:1:1e7", "motorway")])
def test_certify_weights_beyond_the_range_are_refused(tmp_path, hes_command, factors, weight):
    # 1e308 each gave a certificate of NaN (exit 0, "NaN" in certificate.json); 1e306 gave inf;
    # 5e-324 alone gave 501.00 g/km for a phase of 500.82 (digits lost in subnormal numbers).
    with pytest.raises(hes.InputError) as e:
        hes.certify(SMALL, factors=factors)
    assert e.value.field == "factors" and f"the {weight} weight must be 0 or lie in [1e-06, 1e+06]" in e.value.reason
    one_line(run(hes_command, "certify", SMALL, "--factors", factors, "--quiet", "--out", tmp_path / "o"), 2, "hes",
             f"factors: the {weight} weight must be 0 or lie in")
    assert not (tmp_path / "o").exists()


def test_certify_weights_at_the_bounds_are_finite():
    assert weighting.user_factor_set("1e6:0:1e-6").weights() == {"urban": 1e6, "rural": 0.0, "motorway": 1e-6}
    w = hes.certify(SMALL, factors=(1e6, 1e6, 1e6)).weighted
    assert all(math.isfinite(v) for k, v in w.items() if isinstance(v, float))
    assert w["co2_g_per_km"] == pytest.approx(hes.certify(SMALL, factors="1:1:1").weighted["co2_g_per_km"], rel=1e-12)


# --------------------------------------------------------------- an output whose place holds a folder

def test_a_folder_in_the_place_of_summary_json_leaves_the_older_steps(tmp_path, hes_command, hes_cli_command):
    # The steps.csv was renamed over the older one before the rename of summary.json failed
    # (exit 4): the older table was lost and the new one sat beside no summary.
    for i, command in enumerate((hes_command, hes_cli_command)):
        out = tmp_path / f"o{i}"
        (out / "summary.json").mkdir(parents=True)
        (out / "steps.csv").write_text("older\n")
        prog = os.path.basename(command)
        one_line(run(command, "run", SMALL, "--quiet", "--out", out), 4, prog, f'cannot write "{out}/summary.json" (Is a directory)')
        assert (out / "steps.csv").read_text() == "older\n" and sorted(os.listdir(out)) == ["steps.csv", "summary.json"]


def test_a_folder_in_the_place_of_the_certificate_leaves_the_older_result(tmp_path, hes_command):
    out = tmp_path / "o"
    (out / "certificate.json").mkdir(parents=True)
    (out / "steps.csv").write_text("older\n")
    (out / "summary.json").write_text("{}\n")
    one_line(run(hes_command, "certify", SMALL, "--quiet", "--out", out), 4, "hes", "certificate.json\" (Is a directory)")
    assert (out / "steps.csv").read_text() == "older\n" and (out / "summary.json").read_text() == "{}\n"
    assert sorted(os.listdir(out)) == ["certificate.json", "steps.csv", "summary.json"]


def test_write_all_with_a_folder_in_the_place_of_a_later_file_changes_nothing(tmp_path):
    # hes vecto run/import/compare: summary.parquet and summary.csv were replaced before run.json
    # (a folder) failed.
    (tmp_path / "a.csv").write_text("older\n")
    (tmp_path / "b.json").mkdir()
    (tmp_path / "stale.csv").write_text("kept\n")
    with pytest.raises(hes._core.OutputError, match=r'cannot write ".*b.json" \(Is a directory\)'):
        outputs.write_all([(tmp_path / "a.csv", outputs.text_writer("new\n")), (tmp_path / "b.json", outputs.text_writer("{}"))],
                          stale=[tmp_path / "stale.csv"])
    assert (tmp_path / "a.csv").read_text() == "older\n" and (tmp_path / "stale.csv").read_text() == "kept\n"
    assert sorted(os.listdir(tmp_path)) == ["a.csv", "b.json", "stale.csv"]


# --------------------------------------------------------------- acceleration limits

VDRI = "<s>,<v>,<grad>,<stop>\n0,0,0,2\n100,50,0,0\n2000,50,0,0\n3000,0,0,0\n"
VACC_HEAD = "v [km/h],acc [m/s2],dec [m/s2]\n"


@pytest.mark.parametrize("rows, reason", [("0,1e-300,-1\n100,1e-300,-1\n", "must be an acceleration in [0.01, 10] m/s2, point 1"),
                                          ("0,1,-1\n100,0.3334,-1\n", "extrapolates to an acceleration below 0.01 m/s2")])
def test_an_acceleration_limit_that_never_gets_the_truck_going_is_refused(tmp_path, hes_command, hes_cli_command, rows, reason):
    # acc 1e-300 m/s2 was accepted: the 3 km cycle took 7.7e151 s at 1.4e-148 km/h and
    # 2.8e151 g CO2/km, exit 0 without a warning.
    (tmp_path / "c.vdri").write_text(VDRI)
    (tmp_path / "slow.vacc").write_text(VACC_HEAD + rows)
    with pytest.raises(hes.InputError) as e:
        hes.simulate(SMALL, cycle=tmp_path / "c.vdri", acceleration_limits=tmp_path / "slow.vacc")
    assert e.value.field == f"{tmp_path / 'slow.vacc'}.acc" and reason in e.value.reason
    one_line(run(hes_command, "run", SMALL, "--cycle", tmp_path / "c.vdri", "--acceleration-limits", tmp_path / "slow.vacc",
                 "--quiet", "--out", tmp_path / "o"), 2, "hes", reason)
    assert not (tmp_path / "o").exists()
    ok = {"speed_kmh": [0, 100], "acc_mps2": [0.01, 0.01], "dec_mps2": [-1, -1]}  # the bound itself runs
    assert hes.simulate(SMALL, cycle=tmp_path / "c.vdri", acceleration_limits=ok).summary["distance_km"] == pytest.approx(3.0)


# --------------------------------------------------------------- hes vecto compare on a variant of VECTO's results

VECTO = REPO.parent / "shared" / "reference" / "vecto"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
RESULTS_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"
VSUM = "40t_Long_Haul_Truck.vsum"
VMOD = "40t_Long_Haul_Truck_RegionalDeliveryEmptyLoading.vmod"
needs_reference = pytest.mark.skipif(not (JOB_40T.exists() and (VECTO / "declaration").is_dir()),
                                     reason=f"VECTO reference data not found at {VECTO}")


def one_run_results(tmp_path, edit_vsum=None, edit_vmod=None):
    """VECTO's 3.0.1 results of the 40 t truck cut to one run (its .vsum and one .vmod), built
    from ../shared at test time."""
    folder = tmp_path / "results"
    folder.mkdir()
    for name, edit in ((VSUM, edit_vsum), (VMOD, edit_vmod)):
        text = (RESULTS_301 / name).read_text(encoding="utf-8-sig")
        (folder / name).write_text(edit(text) if edit else text, encoding="utf-8")
    return folder


def json_numbers_are_finite(path):
    json.loads(path.read_text(), parse_constant=lambda name: pytest.fail(f"{path.name} holds {name}"))


@needs_reference
def test_compare_of_one_run_writes_valid_json(tmp_path, hes_command):
    # R^2 over one run is undefined: comparison.json held "r_squared": NaN (not JSON) and
    # comparison.md "R^2 nan", from VECTO's own results cut to one run.
    results = one_run_results(tmp_path)
    p = run(hes_command, "vecto", "compare", JOB_40T, results, "--declaration", VECTO / "declaration", "--no-plots",
            "--out", tmp_path / "o", timeout=600)
    assert p.returncode == 0, p.stderr
    json_numbers_are_finite(tmp_path / "o" / "comparison.json")
    summary = json.loads((tmp_path / "o" / "comparison.json").read_text())["summary"]
    assert all(s["r_squared"] is None for s in summary.values())
    assert "nan" not in (tmp_path / "o" / "comparison.md").read_text()


@needs_reference
def test_compare_missions_with_a_vsum_time_of_zero_writes_valid_json(tmp_path, hes_command):
    # A .vsum time of 0 s left no driving-time difference: the summary's mean and max were NaN.
    def zero_time(text):
        lines = text.splitlines()
        column = lines[0].split(",").index("time [s]")
        rows = [line.split(",") for line in lines[1:]]
        for row in rows:
            row[column] = "0"
        return "\n".join([lines[0]] + [",".join(r) for r in rows]) + "\n"

    results = one_run_results(tmp_path, edit_vsum=zero_time)
    p = run(hes_command, "vecto", "compare", JOB_40T, results, "--declaration", VECTO / "declaration", "--missions",
            "--out", tmp_path / "o", timeout=900)
    assert p.returncode == 0, p.stderr
    json_numbers_are_finite(tmp_path / "o" / "missions_comparison.json")
    summary = json.loads((tmp_path / "o" / "missions_comparison.json").read_text())["summary"]
    assert summary["time_s"] == {"mean_absolute_error_percent": None, "max_absolute_error_percent": None}
    assert summary["co2_g_per_km"]["mean_absolute_error_percent"] >= 0


@needs_reference
@pytest.mark.parametrize("name", [VSUM, VMOD])
def test_a_vecto_results_column_named_twice_is_refused(tmp_path, hes_command, name):
    # A .vmod with v_act twice was exit 3 (a numpy broadcast ValueError); a .vsum took the last.
    column = "v_act [km/h]" if name == VMOD else "CO2 [g/km]"
    other = "v_targ" if name == VMOD else "CO2 [g/tkm]"
    edit = lambda text: text.replace(other, column, 1)
    results = one_run_results(tmp_path, **({"edit_vmod": edit} if name == VMOD else {"edit_vsum": edit}))
    one_line(run(hes_command, "vecto", "compare", JOB_40T, results, "--declaration", VECTO / "declaration", "--no-plots",
                 "--out", tmp_path / "o", timeout=600), 2, "hes", f"{name}: column '{column}': appears twice in the header")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------- Python numbers beyond a double

def test_a_python_int_beyond_a_double_is_bad_input():
    # A vehicle dict's 10**400 raised RuntimeError ("Unable to cast Python instance of type
    # <class 'int'>"), a cycle dict's an OverflowError; a file's is "number overflow" (exit 2).
    vehicle = json.loads(SMALL.read_text())
    vehicle["vehicle"]["curb_mass_kg"] = 10 ** 400
    with pytest.raises(hes.InputError) as e:
        hes.simulate(vehicle)
    assert e.value.field == "vehicle.curb_mass_kg" and e.value.reason == "is a whole number beyond a double"
    vehicle["vehicle"]["curb_mass_kg"] = 2 ** 64  # beyond a long long, within a double: the range rule
    with pytest.raises(hes.InputError, match=r"vehicle.curb_mass_kg: must lie in \[100, 200000\]"):
        hes.simulate(vehicle)
    with pytest.raises(hes.InputError) as e:
        hes.simulate(SMALL, cycle={"time_s": [0, 1, 10 ** 400], "speed_kmh": [0, 5, 10]})
    assert e.value.field == "cycle.time_s" and e.value.reason == "holds a number beyond a double"
