"""corhda_control.smoothing against scipy.ndimage (the filters it stands for in the controller)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from corhda_control.smoothing import gaussian_smooth, running_max


@pytest.mark.parametrize("shape,axis", [((500,), -1), ((400, 8), 0), ((3, 7), 0), ((8, 300), 1)])
@pytest.mark.parametrize("sigma", [0.7, 3.0, 12.5, 40.0])
def test_the_gaussian_is_scipys_with_nearest_edges(shape, axis, sigma):
    x = np.random.default_rng(1).normal(size=shape).cumsum(axis=axis)
    want = gaussian_filter1d(x, sigma, axis=axis, mode="nearest")
    assert np.allclose(gaussian_smooth(x, sigma, axis=axis), want, rtol=0.0, atol=1e-12 * np.abs(x).max())


@pytest.mark.parametrize("shape,axis", [((500,), -1), ((400, 8), 0), ((5,), 0)])
@pytest.mark.parametrize("size", [1, 3, 21, 201])
def test_the_running_max_is_scipys_with_nearest_edges(shape, axis, size):
    x = np.random.default_rng(2).normal(size=shape)
    assert np.array_equal(running_max(x, size, axis=axis), maximum_filter1d(x, size, axis=axis, mode="nearest"))


def test_bad_widths_are_refused():
    with pytest.raises(ValueError, match="sigma 0.0"):
        gaussian_smooth(np.zeros(5), 0.0)
    with pytest.raises(ValueError, match="odd size"):
        running_max(np.zeros(5), 4)
