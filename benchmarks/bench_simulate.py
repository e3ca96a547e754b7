"""Cost of one hes.simulate call from Python, by the way the vehicle is given (figures, not a test).

    python benchmarks/bench_simulate.py [CALLS]

Prints the median and best of CALLS calls (default 400) of each form, timed with perf_counter.
A dict given again unchanged is recognised by comparison with a snapshot of it (no digest); one
edited in place between calls has its digest taken (SHA-256 of its CBOR form).
"""
import json
import os
import sys
import tempfile
import time

import hes


def figures(fn, calls):
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2], times[0]


def main():
    calls = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    text = hes.api.default_vehicle_text()
    vehicle_dict = json.loads(text)
    folder = tempfile.mkdtemp()
    path = os.path.join(folder, "vehicle.json")
    with open(path, "w") as f:
        f.write(text)
    settled = os.path.join(folder, "settled.json")  # older than 2 s when timed: its digest is kept (docs/robustness.md)
    with open(settled, "w") as f:
        f.write(text)
    written_at = time.time()
    edited = json.loads(text)
    masses = [edited["vehicle"]["curb_mass_kg"], edited["vehicle"]["curb_mass_kg"] + 1.0]

    def flip():  # two contents in turn: each call takes the digest, the vehicle loaded for it is reused
        masses.reverse()
        edited["vehicle"]["curb_mass_kg"] = masses[0]

    vehicle, vehicle_record = hes.api.load_vehicle(None)
    cycle, cycle_record = hes.api.load_cycle(None)
    forms = [
        ("hes.simulate() (embedded inputs, DataFrame out)", lambda: hes.simulate()),
        ("hes.simulate(record_steps=False)", lambda: hes.simulate(record_steps=False)),
        ("hes.simulate(path), a file written < 2 s ago, again", lambda: (os.utime(path), hes.simulate(path))),
        ("hes.simulate(path), a file older than 2 s, again", lambda: hes.simulate(settled)),
        ("hes.simulate(dict), the same dict again", lambda: hes.simulate(vehicle_dict)),
        ("hes.simulate(dict), edited in place each call (digest)", lambda: (flip(), hes.simulate(edited))),
        ("_core.run_loaded alone (preparation, run, step table)",
         lambda: hes._core.run_loaded(vehicle, cycle, [vehicle_record, cycle_record])),
        ("_core.load_vehicle_dict alone", lambda: hes._core.load_vehicle_dict(vehicle_dict)),
    ]
    time.sleep(max(0.0, written_at + 2.1 - time.time()))
    for _, fn in forms:
        fn()  # warm: imports, the embedded inputs, the file's cache entry
    print(f"load average {os.getloadavg()[0]:.2f}, {calls} calls each")
    for name, fn in forms:
        median, best = figures(fn, calls)
        print(f"{name:56s} median {median * 1e3:7.3f} ms   best {best * 1e3:7.3f} ms")
    os.remove(path)
    os.remove(settled)
    os.rmdir(folder)


if __name__ == "__main__":
    main()
