"""Tests of robomodel.arrays: finite_array, the check of numeric input at every boundary."""

import numpy as np
import pytest

from robomodel.arrays import finite_array
from robomodel.errors import DataError


def test_float64_comes_back_as_it_is_and_other_numbers_as_float64():
    q = np.array([0.1, -0.2])
    assert finite_array(q, "q") is q
    batch = np.ones((4, 3))
    assert finite_array(batch, "q") is batch
    for value in ([1, 2], np.float32([1, 2]), np.array([1, 2], dtype=object), 3):
        out = finite_array(value, "q")
        assert out.dtype == np.float64
        np.testing.assert_array_equal(out, np.asarray(value, dtype=np.float64))


@pytest.mark.parametrize(
    ("value", "message", "row"),
    [
        ([0.0, np.nan], "q must be finite, got nan in column 1", None),
        ([[1.0, 2.0], [3.0, -np.inf]], "q must be finite, got -inf in column 1", 1),
        ([1 + 2j], "q must be real numbers, got dtype complex128", None),
        (["a"], "q must be real numbers", None),
        (np.array([True]), "q must be real numbers, got dtype bool", None),
    ],
)
def test_non_finite_and_non_numbers_are_a_data_error_naming_the_field(value, message, row):
    with pytest.raises(DataError, match=f"^planar-2r: {message}") as err:
        finite_array(value, "q", "planar-2r")
    assert err.value.field == "q"
    assert getattr(err.value, "row", None) == row


def test_huge_finite_values_pass():
    # Their sum of squares overflows; the exact test then clears them.
    with np.errstate(over="ignore"):
        out = finite_array(np.array([1e200, -1e200]), "q")
    np.testing.assert_array_equal(out, [1e200, -1e200])
