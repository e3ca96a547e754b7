"""hes.prepare: one prepared vehicle, many runs. Threaded runs equal serial ones bit for bit, and
a variant equals the same change made in the vehicle file."""
import copy
import json

import pytest

import hes
from conftest import REPO

SMALL = REPO / "tests" / "data" / "small_vehicle.json"


def _vehicle_dict(path=None):
    return json.loads(hes.default_vehicle_text() if path is None else path.read_text())


def _comparable(document):
    """summary.json without the input records (the vehicle file's digest differs by design) and
    without the variant's record (options.variant: what the variant changed, absent from a run of
    the changed file)."""
    d = dict(document)
    d.pop("inputs")
    d["options"] = {k: v for k, v in d["options"].items() if k != "variant"}
    return d


def test_prepared_simulate_equals_hes_simulate():
    p = hes.prepare()
    a, b = p.simulate(), hes.simulate()
    assert a.document == b.document
    assert a.steps.equals(b.steps)


@pytest.mark.parametrize("model", ["paper", "vecto"])
def test_threaded_runs_are_bit_identical_to_serial_ones(model):
    options = {"rolling_resistance": "paper"} if model == "vecto" else {}
    p = hes.prepare(model=model, model_options=options)
    variants = [{"payload_fraction": f / 10, "cda_m2": 4 + f / 10} for f in range(11)]
    threaded = p.simulate_many(None, variants, threads=2)
    serial = p.simulate_many(None, variants, threads=1)
    one_by_one = [p.simulate(**v, record_steps=False).document for v in variants]
    assert threaded == serial == one_by_one
    # Different loadings give different results (the variants reach the physics).
    assert len({d["summary"]["co2_g"] for d in threaded}) == len(variants)


VARIANTS = [
    ("payload_fraction", 0.9, ("vehicle", "payload_fraction")),
    ("passengers", 3, ("vehicle", "passengers")),
    ("cda_m2", 4.2, ("vehicle", "cda_m2")),
    ("rolling_resistance_coefficient", 0.0071, ("vehicle", "rolling_resistance_coefficient")),
    ("final_drive_ratio", 4.1, ("final_drive", "ratio")),
]


@pytest.mark.parametrize("model", ["paper", "vecto"])
@pytest.mark.parametrize("key,value,path", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_a_variant_equals_the_same_change_in_the_vehicle_file(key, value, path, model):
    options = {"rolling_resistance": "paper"} if model == "vecto" else {}
    base = _vehicle_dict()
    changed = copy.deepcopy(base)
    changed[path[0]][path[1]] = value
    via_variant = hes.prepare(base, model=model, model_options=options).simulate(**{key: value})
    via_file = hes.simulate(changed, model=model, model_options=options)
    assert _comparable(via_variant.document) == _comparable(via_file.document)
    assert via_variant.steps.equals(via_file.steps)
    assert via_variant.summary != hes.simulate(base, model=model, model_options=options).summary


def test_simulate_many_pairs_cycles_and_variants_in_input_order():
    p = hes.prepare(SMALL)
    cycles = [None, "tests/golden/cycles/altitude.csv"]
    cycles = [None if c is None else REPO / c for c in cycles]
    pairs = p.simulate_many(cycles, [{"payload_fraction": 0.2}, {"payload_fraction": 0.8}], threads=2)
    assert [d["options"]["payload_fraction"] for d in pairs] == [0.2, 0.8]
    assert pairs[1]["inputs"][1]["source"].endswith("altitude.csv")
    assert _comparable(pairs[1]) == _comparable(p.simulate(cycles[1], payload_fraction=0.8, record_steps=False).document)


def test_bad_variants_name_the_field():
    p = hes.prepare()
    with pytest.raises(hes.InputError) as e:
        p.simulate_many(None, [{"payload_fraction": 0.5}, {"cda_m2": -1}])
    assert e.value.field == "variants[1].cda_m2"
    with pytest.raises(hes.InputError) as e:
        p.simulate(mass_kg=3)
    assert e.value.field == "mass_kg"
    with pytest.raises(hes.InputError) as e:
        p.simulate_many([None, None, None], [{}, {}])
    assert e.value.field == "variants"


@pytest.mark.parametrize("key,value,path", [VARIANTS[0], VARIANTS[2], VARIANTS[4]], ids=["payload", "cda", "final_drive"])
def test_a_variant_of_the_imported_vecto_truck_equals_the_file_change(key, value, path):
    """Per-axle rolling resistance (depends on the mass), the declaration crosswind table (built
    from CdA) and the triangulated axle loss map (built with the ratio) are all re-derived."""
    import sys

    sys.path.insert(0, str(REPO / "tools"))
    import make_golden

    text = make_golden._vecto_vehicle_text()
    if text is None:
        pytest.skip(f"VECTO reference data absent ({make_golden.VECTO_JOB})")
    base = json.loads(text)
    changed = copy.deepcopy(base)
    changed[path[0]][path[1]] = value
    via_variant = hes.prepare(base, model="vecto").simulate(**{key: value})
    via_file = hes.simulate(changed, model="vecto")
    assert _comparable(via_variant.document) == _comparable(via_file.document)
    assert via_variant.steps.equals(via_file.steps)
