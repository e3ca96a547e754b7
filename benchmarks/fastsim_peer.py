"""Peer half of the HES benchmark: time FASTSim 3 on a class-8 truck over HHDDT cruise.

The case (vehicle + cycle) lives in <repo>/../shared/reference/fastsim; see its README.
Only the simulation of one cycle is timed, never loading or result extraction.
"""
from __future__ import annotations

import csv
import statistics
import time
from importlib import metadata
from pathlib import Path

VEHICLE_FILE = "Line_Haul_Conv.yaml"
CYCLE_FILE = "HHDDTCruiseSmooth.csv"


def default_reference_dir() -> Path:
    repo = Path(__file__).resolve().parent.parent
    return repo.parent / "shared" / "reference" / "fastsim"


def _import_fastsim():
    # Imported lazily so the module itself loads without the (optional) peer installed.
    try:
        import fastsim
    except ImportError as exc:
        raise RuntimeError(
            "fastsim is not installed; run `pip install -r benchmarks/requirements.txt`"
        ) from exc
    return fastsim


def _read_cycle_columns(csv_path: Path) -> tuple[list[float], list[float], list[float]]:
    with open(csv_path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    times = [float(r["cycSecs"]) for r in rows]
    speeds = [float(r["cycMps"]) for r in rows]
    grades = [float(r["cycGrade"]) for r in rows]  # cycRoadType has no FASTSim-3 counterpart
    return times, speeds, grades


def load_fastsim_case(reference_dir: str | Path | None = None, n_steps: int = 1800):
    """Return (vehicle, cycle) as fastsim 3 objects; cycle on a 1 Hz grid 0..n_steps s."""
    import numpy as np

    fastsim = _import_fastsim()
    reference_dir = Path(reference_dir) if reference_dir is not None else default_reference_dir()
    vehicle_path, cycle_path = reference_dir / VEHICLE_FILE, reference_dir / CYCLE_FILE
    missing = [str(p) for p in (vehicle_path, cycle_path) if not p.is_file()]
    if missing:
        raise RuntimeError(f"FASTSim reference files missing: {', '.join(missing)}")

    # from_file recognises the FASTSim-2 layout and converts it (same result as the
    # deprecated from_f2_file, minus its UserWarning).
    vehicle = fastsim.Vehicle.from_file(str(vehicle_path))

    times, speeds, grades = _read_cycle_columns(cycle_path)
    if n_steps < 1 or n_steps > times[-1]:
        raise RuntimeError(f"n_steps={n_steps} outside the cycle's 1..{int(times[-1])} s span")
    # Source samples sit at half-second offsets (69.5, 70.5, ...): linear interpolation
    # onto whole seconds, identical to fastsim's own Cycle.resample(1).
    grid_s = np.arange(n_steps + 1, dtype=float)
    cycle = fastsim.Cycle.from_dict({
        "time_seconds": grid_s.tolist(),
        "speed_meters_per_second": np.interp(grid_s, times, speeds).tolist(),
        "grade": np.interp(grid_s, times, grades).tolist(),
    })
    return vehicle, cycle


def _fuel_check(sim_drive) -> dict:
    """Physical totals from a finished run, proving the simulation really happened."""
    result = sim_drive.to_dict()
    conv = result["veh"]["pt_type"]["Conv"]
    fuel_j = conv["fc"]["state"]["energy_fuel_joules"]
    return {
        "fuel_energy_MJ": fuel_j / 1e6,
        # fastsim 3 converts the F2 file's fuel to 43.2 MJ/kg (diesel-like LHV).
        "fuel_kg": fuel_j / conv["fs"]["specific_energy_joules_per_kilogram"],
        "distance_km": result["veh"]["state"]["dist_meters"] / 1e3,
        "trace_met": result["veh"]["state"]["cyc_met_overall"],
        "steps_simulated": result["veh"]["state"]["i"],
    }


def time_fastsim(n_steps: int = 1800, repeats: int = 20, reference_dir=None) -> dict:
    """Median wall time of SimDrive.run() over one cycle, after 2 untimed warm-ups."""
    fastsim = _import_fastsim()
    vehicle, cycle = load_fastsim_case(reference_dir, n_steps)
    warmups = 2
    durations_s = []
    for run_index in range(warmups + repeats):
        # SimDrive copies vehicle and cycle, so each run starts from a clean state;
        # construction stays outside the timed region.
        sim_drive = fastsim.SimDrive(vehicle, cycle)
        start = time.perf_counter()
        sim_drive.run()  # walk() is the deprecated alias
        elapsed = time.perf_counter() - start
        if run_index >= warmups:
            durations_s.append(elapsed)
    return {
        "median_s": statistics.median(durations_s),
        "min_s": min(durations_s),
        "repeats": repeats,
        "n_steps": n_steps,
        "fastsim_version": metadata.version("fastsim"),
        "fuel_or_energy_check": _fuel_check(sim_drive),
    }


if __name__ == "__main__":
    figures = time_fastsim()
    check = figures["fuel_or_energy_check"]
    print(f"fastsim {figures['fastsim_version']}: {figures['n_steps']} steps, "
          f"median {figures['median_s'] * 1e3:.2f} ms (min {figures['min_s'] * 1e3:.2f} ms, "
          f"{figures['repeats']} repeats)")
    print(f"fuel {check['fuel_kg']:.3f} kg = {check['fuel_energy_MJ']:.1f} MJ over "
          f"{check['distance_km']:.2f} km, trace met: {check['trace_met']}, "
          f"steps simulated: {check['steps_simulated']}")
