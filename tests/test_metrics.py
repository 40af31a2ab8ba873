"""The paper's nearest-point error and RMSE."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mocapinterp.metrics import nearest_point_error, nearest_sq_distances, rmse

pts = st.integers(1, 30).flatmap(
    lambda n: arrays(np.float64, (n, 3), elements=st.floats(-100, 100)))


def _brute(q, t):
    d2 = ((q[:, None, :] - t[None, :, :]) ** 2).sum(-1)
    return d2.min(axis=1)


@pytest.mark.parametrize(("orig", "res", "o2r", "r2o"), [
    ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 0, 0], [2, 0, 0]], 1.0, 0.0),
    ([[0, 0, 0]], [[3, 4, 0], [0, 0, 2]], 4.0, 4.0 + 25.0),
    ([[0, 0, 0], [10, 0, 0]], [[1, 0, 0]], 1.0 + 81.0, 1.0),
])
def test_hand_computed(orig, res, o2r, r2o):
    o, r = np.array(orig, float), np.array(res, float)
    assert nearest_point_error(o, r) == o2r
    assert nearest_point_error(o, r, direction="resampled-to-original") == r2o


@settings(deadline=None)
@given(pts, pts)
def test_against_brute_force(a, b):
    np.testing.assert_allclose(nearest_sq_distances(a, b), _brute(a, b), rtol=1e-9, atol=1e-9)
    assert nearest_point_error(a, b) == pytest.approx(_brute(a, b).sum(), rel=1e-9, abs=1e-9)
    assert nearest_point_error(a, b, direction="resampled-to-original") == pytest.approx(
        _brute(b, a).sum(), rel=1e-9, abs=1e-9)


def test_nan_samples_are_left_out():
    o = np.array([[0.0, 0, 0], [5, 0, 0], [np.nan, 0, 0]])
    r = np.array([[np.nan, np.nan, np.nan], [4.0, 0, 0]])
    assert nearest_sq_distances(o, r)[:2].tolist() == [16.0, 1.0]
    assert np.isnan(nearest_sq_distances(o, r)[2])
    assert nearest_point_error(o, r) == 17.0
    assert np.isnan(nearest_sq_distances(o, np.full((2, 3), np.nan))).all()


def test_validation():
    with pytest.raises(ValueError, match="unknown direction"):
        nearest_point_error(np.zeros((1, 3)), np.zeros((1, 3)), direction="both")
    with pytest.raises(ValueError, match="n x 3"):
        nearest_point_error(np.zeros((1, 2)), np.zeros((1, 3)))


def test_rmse():
    a = np.array([[0.0, 0, 0], [0, 3, 4], [np.nan, 0, 0]])
    assert rmse(a, np.zeros((3, 3))) == pytest.approx(np.sqrt(12.5))
    assert np.isnan(rmse(np.full((2, 3), np.nan), np.zeros((2, 3))))
    with pytest.raises(ValueError, match="same"):
        rmse(np.zeros((2, 3)), np.zeros((3, 3)))
