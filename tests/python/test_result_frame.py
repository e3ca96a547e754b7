"""hes.Result.steps: dtypes from the C++ step-column table, float columns without a copy of the
C++ table, and the same values as the CSV the run writes."""
import io

import numpy as np
import pandas as pd

import hes
from hes import _core


def test_dtypes_follow_the_step_column_table():
    steps = hes.simulate().steps
    assert list(steps.columns) == list(_core.STEP_COLUMNS)
    for name, kind in zip(_core.STEP_COLUMNS, _core.STEP_COLUMN_KINDS):
        expected = {"float": np.float64, "int": np.int64}.get(kind)
        if expected is None:
            assert isinstance(steps[name].dtype, pd.CategoricalDtype), name
        else:
            assert steps[name].dtype == expected, name


def test_float_columns_are_views_of_the_cpp_table(tmp_path):
    r = hes.simulate()
    table = r._output.steps
    assert table.flags.f_contiguous  # one contiguous array per column
    assert np.shares_memory(r.steps["engine_speed_rpm"].to_numpy(), table)
    r.write(tmp_path)
    written = pd.read_csv(tmp_path / "steps.csv")
    np.testing.assert_array_equal(written["engine_speed_rpm"].to_numpy(), r.steps["engine_speed_rpm"].to_numpy())
    assert written["phase"].tolist() == r.steps["phase"].astype(str).tolist()


def test_the_frame_can_be_edited_in_place():
    steps = hes.simulate().steps
    steps.loc[0, "speed_kmh"] = 12.5
    assert steps.loc[0, "speed_kmh"] == 12.5


def _same(a, b):
    """Equal with the same types, key order and float bits (NaN never appears: null is None)."""
    assert type(a) is type(b), (a, b)
    if isinstance(a, dict):
        assert list(a) == list(b)
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, float):
        assert a.hex() == b.hex()
    else:
        assert a == b


def test_summary_document_is_the_summary_json_parsed(tmp_path):
    import json

    # A run with phases, one without (null figures of an empty phase would show as None), an idle
    # run (g/km of no distance is null), and a cycle file whose name is not UTF-8 (U+FFFD in both).
    idle = tmp_path / "idle\xff.csv".encode("latin-1").decode("utf-8", "surrogateescape")
    idle.write_text("time_s,speed_kmh\n0,0\n1,0\n2,0\n")
    for r in (hes.simulate(), hes.simulate(record_steps=False),
              hes.simulate(cycle={"time_s": [0, 1, 2, 3], "speed_kmh": [0, 5, 10, 10]}),
              hes.simulate(cycle=idle)):
        document = r._output.summary_document()
        _same(document, json.loads(r._output.summary_json()))
        _same(r.document, document)
    # The path that is not UTF-8 ran (it once met a TypeError in the bindings) and is recorded with U+FFFD.
    assert document["inputs"][1]["source"].endswith("idle\ufffd.csv")
