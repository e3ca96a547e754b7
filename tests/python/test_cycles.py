"""hes.cycles: reading cycles as tables, and real-road logs with a noisy GPS altitude smoothed over
distance (a known hill under synthetic noise: grade recovered, climb not inflated)."""
import numpy as np
import pandas as pd
import pytest

import hes
from hes import cycles

KNOTS_M = [0, 2000, 5000, 6000, 10000, 30000]      # flat, +4 % for 3 km, flat, -3 % for 4 km, flat
ALT_M = [100, 100, 220, 220, 100, 100]
TRUE_CLIMB_M = 120.0


def hill_log(seed, sigma_m=3.0, speed_kmh=60.0, seconds=900):
    rng = np.random.default_rng(seed)
    v = np.full(seconds, speed_kmh)
    v[:20] = np.linspace(0, speed_kmh, 20)
    v[385:400] = np.linspace(speed_kmh, 0, 15)  # a stop on the climb: GPS noise while standing
    v[400:430] = 0.0
    v[430:460] = np.linspace(0, speed_kmh, 30)
    t = np.arange(seconds, dtype=float)
    s = cycles.distance_m(t, v)
    h = np.interp(s, KNOTS_M, ALT_M)
    return pd.DataFrame({"time_s": t, "speed_kmh": v, "altitude_m": h + rng.normal(0, sigma_m, t.size)}), s, h


def true_grade_percent(s_mid):
    return np.select([(s_mid >= 2000) & (s_mid < 5000), (s_mid >= 6000) & (s_mid < 10000)], [4.0, -3.0], 0.0)


def test_noisy_log_is_refused_raw_and_accepted_smoothed():
    log, _, _ = hill_log(0)
    with pytest.raises(hes.InputError) as e:
        hes.simulate(cycle=log, record_steps=False)
    assert e.value.field == "cycle.altitude_m"
    cycle = cycles.real_road_cycle(log)
    r = hes.simulate(cycle=cycle, record_steps=False)
    driven = r.summary["distance_km"] + r.summary["reduced_speed"]["distance_km"]
    assert r.summary["distance_km"] == pytest.approx(cycle.attrs["real_road"]["distance_km"], rel=0.01)


@pytest.mark.parametrize("seed", range(5))
def test_smoothed_grade_recovers_the_hill(seed):
    """3 m white altitude noise at 1 Hz and 60 km/h (raw grades of +-100 % and more): with the
    default 300 m window the grade away from the grade changes (more than window + 20 m from
    them) is within 1.5 percentage points of the true grade everywhere, 0.5 rms; the total climb
    is within 10 % of the true 120 m (the raw signal climbs about ten times that)."""
    log, s, h = hill_log(seed)
    cycle = cycles.real_road_cycle(log)
    g = cycle["grade_percent"].to_numpy()[:-1]
    s_mid = 0.5 * (s[1:] + s[:-1])
    moving = np.diff(s) > 0
    L = cycles.DEFAULT_ALTITUDE_SMOOTHING_M
    away = (np.min(np.abs(s_mid[:, None] - np.array(KNOTS_M[1:5])[None, :]), axis=1) > L + 20) & moving
    err = g[away] - true_grade_percent(s_mid[away])
    assert np.max(np.abs(err)) < 1.5 and np.sqrt(np.mean(err ** 2)) < 0.5
    rec = cycle.attrs["real_road"]
    assert rec["total_climb_measured_m"] > 5 * TRUE_CLIMB_M          # the noise, unsmoothed
    assert abs(rec["total_climb_smoothed_m"] - TRUE_CLIMB_M) < 0.10 * TRUE_CLIMB_M
    assert rec["max_abs_grade_measured_percent"] > 40 > rec["max_abs_grade_smoothed_percent"]


def test_without_noise_a_constant_grade_and_the_climb_are_exact():
    log, s, h = hill_log(0, sigma_m=0.0)
    cycle = cycles.real_road_cycle(log)
    g = cycle["grade_percent"].to_numpy()[:-1]
    s_mid = 0.5 * (s[1:] + s[:-1])
    L = cycles.DEFAULT_ALTITUDE_SMOOTHING_M
    away = (np.min(np.abs(s_mid[:, None] - np.array(KNOTS_M[1:5])[None, :]), axis=1) > L + 20) & (np.diff(s) > 0)
    assert g[away] == pytest.approx(true_grade_percent(s_mid[away]), abs=1e-9)
    assert cycle.attrs["real_road"]["total_climb_smoothed_m"] == pytest.approx(TRUE_CLIMB_M, abs=1e-6)
    # A straight slope through the ends (point reflection keeps it): exact at the first and last step too.
    t = np.arange(200, dtype=float)
    v = np.full(200, 36.0)
    slope = pd.DataFrame({"time_s": t, "speed_kmh": v, "altitude_m": 50 + 0.02 * 10 * t})
    assert cycles.real_road_cycle(slope)["grade_percent"].to_numpy() == pytest.approx(2.0, abs=1e-9)


def test_grade_column_is_smoothed_the_same_way():
    log, s, h = hill_log(1, sigma_m=0.0)
    ds = np.diff(s)
    g = np.concatenate([np.where(ds > 0, np.diff(h) / np.where(ds > 0, ds, 1), 0), [0]]) * 100
    spiky = g.copy()
    spiky[300] = 80.0  # a glitch a raw grade signal would be refused for
    cycle = cycles.real_road_cycle(pd.DataFrame({"time_s": log.time_s, "speed_kmh": log.speed_kmh, "grade_percent": spiky}))
    assert cycle.attrs["real_road"]["altitude_from"].startswith("grade_percent")
    assert np.max(np.abs(cycle["grade_percent"])) < 8
    r = hes.simulate(cycle=cycle, record_steps=False)
    assert r.summary["distance_km"] > 10


def test_smoothing_off_keeps_the_signal_and_bad_windows_are_errors():
    log, s, h = hill_log(0, sigma_m=0.0)
    raw = cycles.real_road_cycle(log, altitude_smoothing_m=0)
    assert raw["altitude_smoothed_m"].to_numpy() == pytest.approx(h)
    for bad in (-1, float("nan"), "x"):
        with pytest.raises(hes.InputError) as e:
            cycles.real_road_cycle(log, altitude_smoothing_m=bad)
        assert e.value.field == "altitude_smoothing_m"
    noisy, _, _ = hill_log(0, sigma_m=30.0)
    with pytest.raises(hes.InputError) as e:
        cycles.real_road_cycle(noisy, altitude_smoothing_m=5)
    assert e.value.field == "altitude_smoothing_m" and "longer window" in e.value.reason


def test_a_window_finer_than_the_grid_allows_leaves_the_altitude_and_memory_alone():
    # 1e-9 m once asked for a grid of 10^13 points (a MemoryError traceback from hes certify).
    log, s, h = hill_log(0, sigma_m=0.0)
    tiny = cycles.real_road_cycle(log, altitude_smoothing_m=1e-9)
    assert tiny["altitude_smoothed_m"].to_numpy() == pytest.approx(h)
    # The grid's points are bounded: a 1 m window over this 13 km log has a 1/50 m step (650,000
    # points), one over a 130 km log would need 6.5 million and gets the bounded grid instead.
    long_s = s * 10
    smoothed = cycles.smooth_altitude(long_s, h, 1.0)
    # A symmetric kernel keeps a straight profile; at a change of grade (at most 4 %) a kernel
    # reaching 1 m either side moves the altitude by less than 4 % of 1 m.
    assert smoothed == pytest.approx(h, abs=0.04)
    assert np.abs(smoothed - h).max() > 0  # it did smooth (the window spans two grid steps)


def test_real_road_certify_from_a_csv_log(tmp_path, hes_command):
    import subprocess

    log, _, _ = hill_log(2)
    path = tmp_path / "log.csv"
    log.rename(columns={"time_s": "time [s]", "speed_kmh": "v [km/h]", "altitude_m": "altitude [m]"}).to_csv(path, index=False)
    c = hes.certify(cycle=path, real_road=True, record_steps=False)
    assert c.weighted["weights"] is None  # no phases: whole-trip figure
    assert c.weighted["co2_g_per_km"] == c.result.summary["co2_g_per_km"]
    assert c.document["cycle"]["real_road"]["altitude_smoothing_m"] == cycles.DEFAULT_ALTITUDE_SMOOTHING_M
    b = hes.certify(cycle=path, real_road=True, phase_boundaries_s=(200, 500), record_steps=False)
    assert b.weighted["weights"] is not None
    p = subprocess.run([hes_command, "certify", "--cycle", str(path), "--real-road"], capture_output=True, text=True)
    assert p.returncode == 0 and "whole-trip CO2" in p.stdout and "smoothed over 300 m" in p.stdout, p.stderr
    p = subprocess.run([hes_command, "certify", "--cycle", str(path)], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1


def test_read_cycle_matches_the_core(repo):
    frame = cycles.read_cycle(repo / "cycles" / "hes_demo_3phase.csv")
    a = hes.simulate(cycle=frame, record_steps=False)
    b = hes.simulate(cycle=repo / "cycles" / "hes_demo_3phase.csv", record_steps=False)
    assert a.summary == b.summary and a.phases == b.phases
