import numpy as np
import pytest

from robomodel.errors import DataError
from robomodel.eval import nmse, position_error


def test_nmse_of_the_mean_is_one_and_of_the_truth_zero():
    rng = np.random.default_rng(0)
    y = rng.normal(size=(500, 3)) * [1.0, 10.0, 0.1]
    np.testing.assert_allclose(nmse(y, np.broadcast_to(y.mean(0), y.shape)), 1.0)
    np.testing.assert_array_equal(nmse(y, y), 0.0)


def test_nmse_is_scale_free_and_inf_on_divergence():
    y = np.linspace(0, 1, 50)[:, None]
    p = y + 0.1
    assert nmse(y, p)[0] == pytest.approx(nmse(1000 * y, 1000 * p)[0])
    assert np.isinf(nmse(y, np.full_like(y, np.inf))[0])


def test_nmse_refuses_constant_truth():
    with pytest.raises(DataError, match="column 1"):
        nmse(np.c_[np.arange(5.0), np.ones(5)], np.zeros((5, 2)))


def test_position_error_is_euclidean():
    assert position_error(np.zeros((1, 3)), np.array([[3.0, 4.0, 0.0]]))[0] == 5.0
