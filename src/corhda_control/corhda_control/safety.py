"""Safety layer: states, watchdog, limit monitor and the start-up tensioning phase.

The thesis describes no safety layer; everything here is an engineering [ASSUMPTION] written
down in docs/controller.md. States (:class:`State`):

``DISABLED``    drives not controlled: the command holds the drives' own set-point, enable off.
``TENSIONING``  start-up (control.md 7.2 "Initial tensioning"): at the held pose, the desired
                tensions ramp sin^2-smoothly from the tensions estimated at enable (0 when
                slack) to the hold FD over ``tension_ramp_s`` while the FC pair ramps in
                (h 0 -> 1) with K_i = K_iMin; a bias equal to (drive set-point - model command)
                at enable fades out over the same ramp, so the first command equals what the
                drive already follows. Done when, after the ramp, |FE_set - FE_act| <
                ``tension_tolerance_counts`` on every FC cable for ``tension_settle_ticks``;
                fault after ``tension_timeout_s``. Plans are queued but not started.
``ACTIVE``      executing plans / holding.
``DISABLING``   controlled stop, FC cables ramp to PC (h -> 0), then DISABLED.
``FAULT``       latched with reasons: a controlled stop along the path, then hold; plans are
                refused; leave it with enable() (re-tensions from the present state).

Fault sources: drive states missing for ``watchdog_ticks`` (integrators hold meanwhile and
the last FE is not re-used, so nothing jumps when states come back), drive status-word fault
bits, |FE_act - FE_set| > ``fe_error_limit_counts`` and estimated tension (Eq. 3.8 + Eq. 3.1
inverted, with the drive's velocity-loop term) above ``tension_stop_max_n``, each for
``limit_debounce_ticks`` consecutive ticks, or below ``tension_stop_min_n`` (slack or broken
cable) for ``slack_debounce_ticks``. The low-tension limit is not armed while tensioning
(cables start slack), nor with ``slack_stop`` false (position-only comparisons).
"""

from __future__ import annotations

import enum

import numpy as np

from .blend import sin2
from .params import ControllerParams


class State(enum.Enum):
    DISABLED = "disabled"
    TENSIONING = "tensioning"
    ACTIVE = "active"
    DISABLING = "disabling"
    FAULT = "fault"


class ControllerStateError(RuntimeError):
    """A request that the present controller state refuses (the message says why)."""


class Watchdog:
    """Counts consecutive 1 ms periods without a fresh drive state."""

    def __init__(self, limit_ticks: int) -> None:
        self.limit = int(limit_ticks)
        self.missed = 0
        self.total_missed = 0
        self.last_tick: int | None = None
        self.ever = False

    def fresh(self, tick: int | None = None) -> int:
        """A drive state arrived. Returns the number of periods missed before it (the larger of
        the :meth:`miss` calls and the gap in ``tick``); the count is then cleared."""
        gap = 0
        if tick is not None and self.last_tick is not None:
            gap = max(int(tick) - self.last_tick - 1, 0)
        if tick is not None:
            self.last_tick = int(tick)
        # tick(None) calls and a tick gap may both report the same missing periods
        before = max(self.missed, gap)
        self.total_missed += max(gap - self.missed, 0)
        self.missed = 0
        self.ever = True
        return before

    def miss(self) -> int:
        """A period passed without a drive state."""
        self.missed += 1
        self.total_missed += 1
        return self.missed

    @property
    def tripped(self) -> bool:
        return self.missed >= self.limit


def debounced_low_row(values: np.ndarray, threshold: float, debounce_ticks: int) -> tuple[int, int] | None:
    """Offline form of the low-tension rule of :class:`LimitMonitor`: the first (row, column)
    of (K, m) ``values`` where a column has stayed below ``threshold`` for ``debounce_ticks``
    consecutive rows (the row at which the stop trips), or None."""
    low = (np.asarray(values, dtype=float) < threshold).astype(np.int32)
    n = int(debounce_ticks)
    if n < 1 or low.shape[0] < n:
        return None
    c = np.cumsum(np.vstack([np.zeros((1, low.shape[1]), np.int32), low]), axis=0)
    full = (c[n:] - c[:-n]) >= n          # row r: rows r .. r+n-1 all low
    if not full.any():
        return None
    r, i = np.argwhere(full)[0]           # row-major: the earliest row first
    return int(r + n - 1), int(i)


class LimitMonitor:
    """Debounced per-cable limits; returns human-readable reasons (cables numbered 1..m)."""

    def __init__(self, params: ControllerParams) -> None:
        m = params.num_cables
        self.p = params
        self.fe_count = np.zeros(m, dtype=int)
        self.low_count = np.zeros(m, dtype=int)
        self.high_count = np.zeros(m, dtype=int)

    def reset(self) -> None:
        self.fe_count[:] = 0
        self.low_count[:] = 0
        self.high_count[:] = 0

    @staticmethod
    def _count(counter: np.ndarray, bad: np.ndarray) -> None:
        counter[:] = np.where(bad, counter + 1, 0)

    def check(self, fe_act: np.ndarray, fe_set: np.ndarray, tension_est: np.ndarray,
              arm_low: bool = True) -> list[str]:
        p = self.p
        fe_err = fe_act - fe_set
        self._count(self.fe_count, np.abs(fe_err) > p.fe_error_limit_counts)
        self._count(self.low_count, (tension_est < p.tension_stop_min_n) & arm_low)
        self._count(self.high_count, tension_est > p.tension_stop_max_n)
        n = p.limit_debounce_ticks
        n_low = p.slack_debounce_ticks
        reasons: list[str] = []
        if self.fe_count.max() < n and self.high_count.max() < n and self.low_count.max() < n_low:
            return reasons
        for i in np.flatnonzero(self.fe_count >= n):
            reasons.append(f"following error on cable {i + 1}: |FE_act - FE_set| = "
                           f"{abs(fe_err[i]):.0f} counts > {p.fe_error_limit_counts:.0f}")
        for i in np.flatnonzero(self.low_count >= n_low):
            reasons.append(f"cable {i + 1} slack or broken: estimated tension {tension_est[i]:.1f} N "
                           f"< {p.tension_stop_min_n:.1f} N")
        for i in np.flatnonzero(self.high_count >= n):
            reasons.append(f"cable {i + 1} over-tensioned: estimated tension {tension_est[i]:.1f} N "
                           f"> {p.tension_stop_max_n:.1f} N")
        return reasons


class TensioningPhase:
    """Start-up tension ramp from slack to the hold FD (see module docstring)."""

    def __init__(self, params: ControllerParams) -> None:
        self.p = params
        self.ramp_ticks = max(int(round(params.tension_ramp_s / params.period_s)), 1)
        self.timeout_ticks = int(round(params.tension_timeout_s / params.period_s))
        self.k = 0
        self.settled_ticks = 0
        m = params.num_cables
        self.f_start = np.zeros(m)
        self.f_hold = np.zeros(m)
        self.bias0 = np.zeros(m)
        self.progress = 0.0

    def start(self, f_start: np.ndarray, f_hold: np.ndarray, bias0: np.ndarray) -> None:
        self.f_start = np.asarray(f_start, dtype=float).copy()
        self.f_hold = np.asarray(f_hold, dtype=float).copy()
        self.bias0 = np.asarray(bias0, dtype=float).copy()
        self.k = 0
        self.settled_ticks = 0
        self.progress = 0.0

    def step(self) -> tuple[np.ndarray, np.ndarray]:
        """Advance one tick: (desired tensions, bias) for this tick."""
        self.k += 1
        s = float(sin2(0.5 * np.pi * min(self.k / self.ramp_ticks, 1.0)))
        self.progress = s
        return self.f_start + s * (self.f_hold - self.f_start), (1.0 - s) * self.bias0

    def update(self, fe_err_fc: np.ndarray | None) -> tuple[bool, str | None]:
        """After :meth:`step`: (done, failure reason). ``fe_err_fc`` = FE_set - FE_act on the FC
        cables (empty for controllers without force control); None = no fresh state."""
        if self.k >= self.ramp_ticks and fe_err_fc is not None:
            ok = fe_err_fc.size == 0 or bool(np.all(np.abs(fe_err_fc) < self.p.tension_tolerance_counts))
            self.settled_ticks = self.settled_ticks + 1 if ok else 0
            if self.settled_ticks >= self.p.tension_settle_ticks:
                return True, None
        if self.k >= self.timeout_ticks:
            worst = "" if fe_err_fc is None or fe_err_fc.size == 0 else \
                f": max |FE_set - FE_act| on the FC cables {np.max(np.abs(fe_err_fc)):.0f} counts"
            return False, f"tensioning did not converge in {self.p.tension_timeout_s:.1f} s{worst}"
        return False, None
