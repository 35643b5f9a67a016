"""TrajectoryBuilder's rows -> columns: the arrays np.asarray makes of each column, whatever the row count."""

from __future__ import annotations

import numpy as np
import pytest

from pen_hand.core.trajectory import columns

NAMES = ["t_ns", "detected", "x", "gap"]


def _asarray_per_column(rows):
    out = {}
    for j, name in enumerate(NAMES):
        first = rows[0][j]
        dtype = bool if isinstance(first, bool) else (np.int64 if isinstance(first, int) else np.float64)
        out[name] = np.asarray([r[j] for r in rows], dtype=dtype)
    return out


def test_columns_are_np_asarray_of_each_column_with_its_first_value_s_type():
    rng = np.random.default_rng(3)
    rows = [(int(k * 20_000), bool(k % 3), float(rng.normal()), None if k == 7 else float(k)) for k in range(1000)]
    rows[5] = (rows[5][0], rows[5][1], 2, rows[5][3])  # an int in a float column is that float
    rows[6] = (2**53 + 1, None, rows[6][2], rows[6][3])  # never through a float: exact; None in a bool column: False
    rows[8] = (rows[8][0] + 0.9, rows[8][1], np.float32(0.5), rows[8][3])  # a float in an int column is truncated
    got, want = columns(rows, NAMES), _asarray_per_column(rows)
    assert list(got) == NAMES
    for name in NAMES:
        assert got[name].dtype == want[name].dtype and got[name].flags.c_contiguous, name
        np.testing.assert_array_equal(got[name], want[name])
    assert np.isnan(got["gap"][7]) and got["x"][5] == 2.0 and got["t_ns"][-1] == 999 * 20_000
    assert got["t_ns"][6] == 2**53 + 1 and not got["detected"][6] and got["t_ns"][8] == 8 * 20_000


def test_a_numpy_scalar_first_makes_a_float_column_as_np_asarray_does():
    rows = [(np.int64(k), np.bool_(k % 2), float(k), 1.0) for k in range(5)]
    got, want = columns(rows, NAMES), _asarray_per_column(rows)
    for name in NAMES:
        assert got[name].dtype == want[name].dtype == np.float64, name
        np.testing.assert_array_equal(got[name], want[name])


def test_no_rows_are_empty_columns_and_an_int_too_large_fails_as_np_asarray_does():
    assert {n: a.size for n, a in columns([], NAMES).items()} == dict.fromkeys(NAMES, 0)
    with pytest.raises(OverflowError):
        columns([(2**70, True, 0.0, 0.0)], NAMES)
