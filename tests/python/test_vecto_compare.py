"""VECTO job import and the HES-vs-VECTO comparison on VECTO's own example vehicles and results
(read from ../shared/reference/vecto; skipped where that folder is absent)."""
import json
import subprocess

import pytest

import hes
from hes.vecto import compare, load_job, write_imported

from conftest import REPO

VECTO = REPO.parent / "shared" / "reference" / "vecto"
DECLARATION = VECTO / "declaration"
JOB_40T = VECTO / "40t-long-haul-truck" / "40t_Long_Haul_Truck.vecto"
JOB_12T = VECTO / "12t-delivery-truck" / "12t Delivery Truck.vecto"
RESULTS_301 = VECTO / "40t-long-haul-truck" / "results-vecto-3.0.1"

needs_reference = pytest.mark.skipif(not JOB_40T.exists(), reason=f"VECTO reference data not found at {VECTO}")


@needs_reference
def test_import_gives_every_mission_and_loading_with_vecto_masses(tmp_path):
    runs = load_job(JOB_40T, DECLARATION)
    assert [(r.mission, r.loading) for r in runs] == [(m, l) for m in ("LongHaul", "RegionalDelivery")
                                                      for l in ("empty", "reference", "full")]
    payloads = {(r.mission, r.loading): r.payload_kg for r in runs}
    assert payloads[("LongHaul", "reference")] == pytest.approx(19300)
    assert payloads[("RegionalDelivery", "reference")] == pytest.approx(12900)
    assert payloads[("LongHaul", "full")] == pytest.approx(25400)
    paths = write_imported(runs, tmp_path)
    for path, run in zip(paths, runs):
        vehicle = hes._core.load_vehicle_json(path.read_text())
        assert vehicle.mass_kg == pytest.approx(7100 + 7500 + run.payload_kg)
    # VECTO's declaration aux totals (vecto-model-notes 4.6).
    aux = {r.mission: r.vehicle["auxiliaries"]["power_w"] for r in runs}
    assert aux["LongHaul"] == pytest.approx(4893.4, abs=0.1)
    assert aux["RegionalDelivery"] == pytest.approx(5105.1, abs=0.1)
    assert len(load_job(JOB_12T, DECLARATION)) == 9


@needs_reference
@pytest.mark.parametrize("mission, loading, rrc", [("LongHaul", "empty", 0.006421), ("LongHaul", "reference", 0.005903),
                                                   ("LongHaul", "full", 0.005806), ("RegionalDelivery", "reference", 0.006014)])
def test_vecto_axle_rolling_resistance_as_the_notes_compute_it(mission, loading, rrc):
    run = next(r for r in load_job(JOB_40T, DECLARATION) if r.mission == mission and r.loading == loading)
    result = hes.simulate(run.vehicle, record_steps=False, model_options={"rolling_resistance": "vecto_axles"})
    assert result.document["vehicle"]["rolling_resistance_coefficient"] == pytest.approx(rrc, abs=1e-6)


@pytest.fixture(scope="module")
def comparison_301():
    if not RESULTS_301.exists():
        pytest.skip(f"VECTO 3.0.1 results not found at {RESULTS_301}")
    return compare.compare(JOB_40T, RESULTS_301, DECLARATION)


def test_configuration_3_vecto_gears_within_targets(comparison_301):
    c = comparison_301
    assert len(c.runs) == 6
    assert c.mean_absolute_error_percent("vecto_gears") <= 0.3
    assert c.max_absolute_error_percent("vecto_gears") <= 0.5
    for run in c.runs:
        for term, vecto in run.vecto_energy_kwh.items():
            if abs(vecto) >= 30:
                ours = run.energy_kwh["vecto_gears"][term]
                assert abs(ours - vecto) <= 0.01 * abs(vecto), (run.mission, run.loading, term, ours, vecto)


def test_configuration_2_own_shifts_within_target(comparison_301):
    assert comparison_301.mean_absolute_error_percent("vecto_own_shifts") <= 1.0


def test_configuration_1_paper_model_is_reported_and_close(comparison_301):
    # The paper reports 1.59 % mean absolute error for its HES against VECTO (Table 6).
    mae = comparison_301.mean_absolute_error_percent("hes_paper")
    assert 0 < mae < 3.0
    assert comparison_301.r_squared("hes_paper") > 0.99
    # Distance comes from VECTO's own speed trace in every configuration; VECTO's summary distance
    # follows the cycle positions and runs up to 0.05 % ahead of that trace.
    for run in comparison_301.runs:
        for km in run.distance_km.values():
            assert km == pytest.approx(run.vecto_distance_km, rel=1e-3)


@needs_reference
def test_command_line_import_and_compare(tmp_path, hes_command):
    p = subprocess.run([hes_command, "vecto", "import", str(JOB_12T), "--declaration", str(DECLARATION),
                        "--out", str(tmp_path / "imported")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    written = sorted((tmp_path / "imported").glob("*.json"))
    assert len(written) == 9
    notes = json.loads((tmp_path / "imported" / "RegionalDelivery_reference.json").read_text())["source"]["import_notes"]
    assert any("1250 rpm" in n for n in notes)  # the 12t gear maps' stray point, reported
    p = subprocess.run([hes_command, "vecto", "compare", str(JOB_40T), "--results", str(RESULTS_301), "--declaration",
                        str(DECLARATION), "--out", str(tmp_path / "cmp")], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "vecto_gears: mean absolute error" in p.stdout
    assert (tmp_path / "cmp" / "comparison.json").exists()
    assert (tmp_path / "cmp" / "LongHaul_reference.png").stat().st_size > 10_000


@needs_reference
@pytest.mark.parametrize("args", [["vecto", "import", "/nonexistent.vecto", "--declaration", "x", "--out", "y"],
                                  ["vecto", "compare", "JOB", "--results", "/nonexistent", "--declaration", "DECL"]])
def test_command_line_bad_input_exits_2(args, hes_command, tmp_path):
    args = [str(JOB_40T) if a == "JOB" else str(DECLARATION) if a == "DECL" else a for a in args]
    p = subprocess.run([hes_command, *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr


def test_against_vecto_22_results_with_its_mean_speed_steps():
    results = VECTO / "40t-long-haul-truck" / "results-vecto-2.2"
    if not results.exists():
        pytest.skip(f"VECTO 2.2 results not found at {results}")
    c = compare.compare(JOB_40T, results, DECLARATION, configurations=["vecto_gears"])
    assert c.vecto_version == "2.2" and len(c.runs) == 6
    assert c.mean_absolute_error_percent("vecto_gears") <= 0.3
    assert c.max_absolute_error_percent("vecto_gears") <= 0.5
