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
