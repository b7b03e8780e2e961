"""The last samples of a per-cycle figure, for the 1 Hz diagnostics of the drive-side nodes (hw_sim,
the ADS bridge): (p50, p99, max, n), then cleared. Pure numpy, no allocation per sample."""

from __future__ import annotations

import numpy as np


class SampleWindow:
    def __init__(self, size: int = 4096) -> None:
        self._v = np.zeros(size)
        self._n = 0

    def add(self, value: float) -> None:
        self._v[self._n % self._v.size] = value
        self._n += 1

    def take(self) -> tuple[float, float, float, int]:
        """(p50, p99, max, n) of the samples since the last take (NaN and 0 when there were none)."""
        n = min(self._n, self._v.size)
        self._n = 0
        if n == 0:
            return float("nan"), float("nan"), float("nan"), 0
        v = self._v[:n]
        p50, p99 = np.percentile(v, (50.0, 99.0))
        return float(p50), float(p99), float(v.max()), n
