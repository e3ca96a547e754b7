"""Checks of the synthetic WHVC-like demonstration cycle and its committed CSV."""

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
try:
    import hes.demo_cycle as demo_cycle
except ImportError:  # package not built/installed yet: use the source tree
    sys.path.insert(0, str(REPO / "python"))
    import hes.demo_cycle as demo_cycle

COMMITTED = REPO / "cycles" / "hes_demo_3phase.csv"
HEADER = "time_s,speed_kmh,grade_percent,phase"

# Published WHVC statistics: name -> (start s, duration s, mean km/h, max km/h).
PUBLISHED = {
    "urban": (0, 900, 21.3, 66.2),
    "rural": (900, 481, 43.6, 75.9),
    "motorway": (1381, 419, 76.7, 87.8),
}
SPEED_TOL_KMH = 0.3


def read_cycle(path):
    """Parse the CSV into (comments, time, speed, grade, phase)."""
    lines = path.read_text(encoding="ascii").split("\n")
    comments = [line for line in lines if line.startswith("#")]
    header_at = len(comments)
    assert lines[:header_at] == comments, "comment lines must come first"
    assert lines[header_at] == HEADER
    rows = [line.split(",") for line in lines[header_at + 1:] if line]
    time_s = np.array([int(r[0]) for r in rows])
    speed = np.array([float(r[1]) for r in rows])
    grade = np.array([float(r[2]) for r in rows])
    phase = np.array([r[3] for r in rows])
    return comments, time_s, speed, grade, phase


@pytest.fixture(scope="module")
def cycle():
    return read_cycle(COMMITTED)


def test_regenerating_gives_committed_file(tmp_path):
    fresh = demo_cycle.write_demo_cycle(tmp_path / "demo.csv")
    assert Path(fresh).read_bytes() == COMMITTED.read_bytes()


def test_generator_arrays_match_file(cycle):
    _, time_s, speed, grade, phase = cycle
    gen = demo_cycle.generate_demo_cycle()
    np.testing.assert_array_equal(gen["time_s"], time_s)
    np.testing.assert_array_equal(gen["speed_kmh"], speed)
    np.testing.assert_array_equal(gen["grade_percent"], grade)
    assert list(gen["phase"]) == list(phase)


def test_file_format_and_disclaimer(cycle):
    text = COMMITTED.read_text(encoding="ascii")
    assert "\r" not in text and text.endswith("\n")
    assert all(line == line.rstrip() for line in text.split("\n"))
    assert text.split("\n")[len(cycle[0]) + 1] == "0,0.00,0,urban"
    comments = " ".join(cycle[0])
    for phrase in ("Synthetic demonstration cycle", "python -m hes.demo_cycle",
                   "WHVC phase statistics", "NOT the regulatory K-WHVC or WHVC trace", "--cycle"):
        assert phrase in comments


def test_time_base_and_flat_road(cycle):
    _, time_s, _, grade, _ = cycle
    np.testing.assert_array_equal(time_s, np.arange(1801))
    assert np.all(grade == 0)


@pytest.mark.parametrize("name", list(PUBLISHED))
def test_phase_statistics(cycle, name):
    _, time_s, speed, _, phase = cycle
    start, duration, mean, vmax = PUBLISHED[name]
    end = start + duration
    # The boundary sample belongs to the phase that starts there; t = 1800 is motorway.
    expected = (time_s >= start) & ((time_s < end) | (end == 1800))
    np.testing.assert_array_equal(phase == name, expected)
    in_phase = speed[phase == name]
    assert abs(in_phase.mean() - mean) <= SPEED_TOL_KMH
    assert abs(in_phase.max() - vmax) <= SPEED_TOL_KMH


def test_urban_has_stops_with_idling(cycle):
    _, _, speed, _, phase = cycle
    urban = speed[phase == "urban"]
    stopped = np.concatenate(([0], (urban == 0).astype(int), [0]))
    edges = np.diff(stopped)
    run_starts, run_ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    # Count stops reached from driving (not the initial standstill), idling >= 5 s.
    stops = [(s, e) for s, e in zip(run_starts, run_ends) if s > 0 and e - s >= 5]
    assert len(stops) >= 6


def test_heavy_truck_dynamics(cycle):
    _, _, speed, _, _ = cycle
    accel = np.diff(speed / 3.6)  # m/s^2 between 1 s samples
    assert np.abs(accel).max() <= 1.0
    # Smooth S-shaped ramps: the acceleration itself changes gradually, phases included.
    assert np.abs(np.diff(accel)).max() <= 0.5


def test_starts_and_ends_at_standstill(cycle):
    _, _, speed, _, _ = cycle
    assert speed[0] == 0 and speed[-1] == 0
    assert np.all(speed >= 0)
