"""Zero-phase smoothing of sampled plans, edges held ("nearest"): a Gaussian and a running maximum.

The same results as scipy.ndimage.gaussian_filter1d / maximum_filter1d with mode="nearest" (and the
Gaussian's truncate = 4: radius int(4 sigma + 0.5)), checked against them in the tests. In numpy
because importing scipy.ndimage cost every controller process ~0.4-0.6 s of CPU at start-up, where
these two filters are all the controller takes from it. Pure numpy.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

TRUNCATE = 4.0      # kernel radius in sigmas (scipy's default)


def _windows(x: np.ndarray, radius: int, axis: int) -> tuple[np.ndarray, int]:
    """Sliding windows (..., n, 2 radius + 1) of ``x`` along ``axis`` (moved last), edges repeated."""
    xm = np.moveaxis(np.asarray(x, dtype=float), axis, -1)
    padded = np.pad(xm, [(0, 0)] * (xm.ndim - 1) + [(radius, radius)], mode="edge")
    return sliding_window_view(padded, 2 * radius + 1, axis=-1), axis


def gaussian_smooth(x: np.ndarray, sigma: float, axis: int = -1) -> np.ndarray:
    """``x`` convolved along ``axis`` with a unit-sum Gaussian of ``sigma`` samples, edges held."""
    sigma = float(sigma)
    if not sigma > 0.0:
        raise ValueError(f"sigma {sigma}: expected > 0 samples")
    radius = int(TRUNCATE * sigma + 0.5)
    t = np.arange(-radius, radius + 1, dtype=float)
    w = np.exp(-0.5 * (t / sigma) ** 2)
    windows, axis = _windows(x, radius, axis)
    return np.moveaxis(windows @ (w / w.sum()), -1, axis)


def running_max(x: np.ndarray, size: int, axis: int = -1) -> np.ndarray:
    """The maximum of ``x`` over a centred window of ``size`` (odd) samples along ``axis``, edges held."""
    size = int(size)
    if size < 1 or size % 2 == 0:
        raise ValueError(f"window of {size} samples: expected an odd size >= 1")
    windows, axis = _windows(x, size // 2, axis)
    return np.moveaxis(windows.max(axis=-1), -1, axis)
