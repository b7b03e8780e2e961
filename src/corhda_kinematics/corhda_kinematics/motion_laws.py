"""Normalised point-to-point motion laws s(tau), tau = t / T in [0, 1], s(0) = 0, s(1) = 1.

For a stroke h travelled in time T: q(t) = q0 + h s(t/T), q_dot = h s'/T,
q_ddot = h s''/T^2, q_dddot = h s'''/T^3. The coefficients are C_v = max s',
C_a = max |s''| and C_j = max |s'''|, so that v_max = C_v h / T and a_max = C_a h / T^2
(Biagiotti and Melchiorri, "Trajectory Planning for Automatic Machines and Robots", ch. 2-3).

All laws start and end at rest with zero acceleration (s' = s'' = 0 at tau = 0 and 1), so
any sequence of them is continuous in position, velocity and acceleration; the 4-5-6-7
polynomial also has zero jerk at the ends. Outside [0, 1] a law holds its end value with
zero derivatives, which lets the planner superpose segments. Derivatives are exact
(closed form), not differenced.

Laws: :class:`Polynomial345`, :class:`Polynomial4567`, :class:`Cycloidal`,
:class:`ModifiedTrapezoid`, :class:`DoubleS` (symmetric trapezoidal-acceleration law with
jerk phases; :meth:`DoubleS.time_optimal` builds the minimum-time one for v/a/j limits and
a distance). :data:`BENCH_LAW` is the double-S with t_a = 4/9, t_j = 8/99 (T units) that
reproduces the two-winch bench ratios C_v = 1.8, C_a = 4.95 of thesis 5.2 (control.md 4.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


class MotionLawError(ValueError):
    """Invalid motion-law parameters."""


#: most grid points :meth:`MotionLaw.numeric_coefficients` evaluates (16 MB per array)
MAX_GRID_SAMPLES = 2_000_001


def _positive(name: str, val: float, where: str) -> float:
    try:
        v = float(val)
    except (TypeError, ValueError):
        raise MotionLawError(f"{where}: {name} = {val!r} is not a number") from None
    if not (math.isfinite(v) and v > 0.0):
        raise MotionLawError(f"{where}: {name} = {v} must be finite and > 0")
    return v


@dataclass(frozen=True)
class MotionProfile:
    """s, s', s'', s''' at the requested tau values (same shape as tau)."""

    s: np.ndarray
    ds: np.ndarray
    dds: np.ndarray
    ddds: np.ndarray


class MotionLaw:
    """Base class: subclasses implement :meth:`_eval` on tau in [0, 1] and the coefficients."""

    name: str = "law"

    def _eval(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def evaluate(self, tau: np.ndarray | float) -> MotionProfile:
        """s and its first three derivatives; held constant (s = 0 or 1, derivatives 0) outside [0, 1]."""
        tau = np.asarray(tau, dtype=float)
        inside = (tau >= 0.0) & (tau <= 1.0)
        tc = np.clip(tau, 0.0, 1.0)
        s, ds, dds, ddds = self._eval(tc)
        s = np.where(tau > 1.0, 1.0, np.where(tau < 0.0, 0.0, s))
        return MotionProfile(s, np.where(inside, ds, 0.0), np.where(inside, dds, 0.0), np.where(inside, ddds, 0.0))

    @property
    def c_v(self) -> float:
        """C_v = max s'."""
        raise NotImplementedError

    @property
    def c_a(self) -> float:
        """C_a = max |s''|."""
        raise NotImplementedError

    @property
    def c_j(self) -> float:
        """C_j = max |s'''| (0 < tau < 1)."""
        raise NotImplementedError

    def numeric_coefficients(self, samples: int = 200001) -> tuple[float, float, float]:
        """(C_v, C_a, C_j) from a dense grid; a second route to the analytic properties."""
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
                or not 2 <= samples <= MAX_GRID_SAMPLES:
            raise MotionLawError(f"numeric_coefficients: samples = {samples!r} must be an integer in "
                                 f"[2, {MAX_GRID_SAMPLES}]")
        prof = self.evaluate(np.linspace(0.0, 1.0, samples))
        return float(np.max(prof.ds)), float(np.max(np.abs(prof.dds))), float(np.max(np.abs(prof.ddds)))

    def duration_for_limits(self, h: float, v_max: float, a_max: float, j_max: float | None = None) -> float:
        """Shortest T so that stroke h respects the limits: max(C_v h/v, sqrt(C_a h/a), cbrt(C_j h/j))."""
        where = f"{self.name}.duration_for_limits"
        if not (isinstance(h, (int, float, np.floating)) and math.isfinite(h) and h >= 0.0):
            raise MotionLawError(f"{where}: stroke h = {h!r} must be finite and >= 0")
        v_max, a_max = _positive("v_max", v_max, where), _positive("a_max", a_max, where)
        if j_max is not None:
            j_max = _positive("j_max", j_max, where)
        if h <= 0.0:
            return 0.0
        t = max(self.c_v * h / v_max, math.sqrt(self.c_a * h / a_max))
        if j_max is not None:
            t = max(t, (self.c_j * h / j_max) ** (1.0 / 3.0))
        return t


@dataclass(frozen=True)
class Polynomial345(MotionLaw):
    """3-4-5 polynomial s = 10 tau^3 - 15 tau^4 + 6 tau^5; C_v = 15/8, C_a = 10/sqrt(3), C_j = 60."""

    name: str = field(default="poly345", init=False)

    def _eval(self, t):
        t2 = t * t
        return (
            t2 * t * (10.0 - 15.0 * t + 6.0 * t2),
            30.0 * t2 * (1.0 - t) ** 2,
            60.0 * t * (1.0 - 3.0 * t + 2.0 * t2),
            60.0 - 360.0 * t + 360.0 * t2,
        )

    c_v = 15.0 / 8.0
    c_a = 10.0 / math.sqrt(3.0)
    c_j = 60.0


@dataclass(frozen=True)
class Polynomial4567(MotionLaw):
    """4-5-6-7 polynomial s = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7 (zero jerk at the ends).

    s' = 140 tau^3 (1 - tau)^3 -> C_v = 35/16; s'' = 420 tau^2 (1 - tau)^2 (1 - 2 tau), maximal
    at 5 tau^2 - 5 tau + 1 = 0 -> C_a = 84 / (5 sqrt 5); s''' = 840 w (1 - 5 w) with w = tau (1 - tau)
    in [0, 1/4]: extrema 42 (w = 1/10) and -52.5 (w = 1/4, tau = 1/2) -> C_j = 52.5.
    """

    name: str = field(default="poly4567", init=False)

    def _eval(self, t):
        w = t * (1.0 - t)
        return (
            t**4 * (35.0 - 84.0 * t + 70.0 * t * t - 20.0 * t**3),
            140.0 * w**3,
            420.0 * w * w * (1.0 - 2.0 * t),
            840.0 * w * (5.0 * t * t - 5.0 * t + 1.0),
        )

    c_v = 35.0 / 16.0
    c_a = 84.0 / (5.0 * math.sqrt(5.0))
    c_j = 52.5


@dataclass(frozen=True)
class Cycloidal(MotionLaw):
    """Cycloidal s = tau - sin(2 pi tau) / (2 pi); C_v = 2, C_a = 2 pi, C_j = 4 pi^2."""

    name: str = field(default="cycloidal", init=False)

    def _eval(self, t):
        w = 2.0 * math.pi
        return t - np.sin(w * t) / w, 1.0 - np.cos(w * t), w * np.sin(w * t), w * w * np.cos(w * t)

    c_v = 2.0
    c_a = 2.0 * math.pi
    c_j = 4.0 * math.pi**2


class _PiecewiseAccel(MotionLaw):
    """Law defined by a piecewise acceleration a(d) = c0 + c1 d + A sin(w d + phi) on segments.

    d is the time since the segment start. Velocity and position are integrated in closed
    form, the integration constants chained at the breakpoints and the whole law scaled so
    that s(1) = 1 (everything is linear in the amplitudes).
    """

    def _setup(self, breaks: list[float], coeffs: list[tuple[float, float, float, float, float]]) -> None:
        br = np.asarray(breaks, dtype=float)
        cf = np.asarray(coeffs, dtype=float)          # (S, 5): c0, c1, A, w, phi
        w = np.where(cf[:, 3] == 0.0, 1.0, cf[:, 3])
        amp = np.where(cf[:, 3] == 0.0, 0.0, cf[:, 2])
        cf = np.column_stack([cf[:, 0], cf[:, 1], amp, w, cf[:, 4]])
        s0 = np.zeros(len(cf))
        v0 = np.zeros(len(cf))
        for k in range(len(cf) - 1):
            d = br[k + 1] - br[k]
            s, v, _, _ = self._seg(cf[k], s0[k], v0[k], np.asarray(d))
            s0[k + 1], v0[k + 1] = s, v
        s_end, _, _, _ = self._seg(cf[-1], s0[-1], v0[-1], np.asarray(br[-1] - br[-2]))
        scale = 1.0 / float(s_end)
        object.__setattr__(self, "_br", br)
        object.__setattr__(self, "_cf", cf * np.array([scale, scale, scale, 1.0, 1.0]))
        object.__setattr__(self, "_s0", s0 * scale)
        object.__setattr__(self, "_v0", v0 * scale)

    @staticmethod
    def _seg(c, s0, v0, d):
        c0, c1, amp, w, phi = c[..., 0], c[..., 1], c[..., 2], c[..., 3], c[..., 4]
        arg = w * d + phi
        jerk = c1 + amp * w * np.cos(arg)
        acc = c0 + c1 * d + amp * np.sin(arg)
        vel = v0 + c0 * d + c1 * d * d / 2.0 + amp / w * (np.cos(phi) - np.cos(arg))
        pos = (
            s0 + v0 * d + c0 * d * d / 2.0 + c1 * d**3 / 6.0
            + amp / w * d * np.cos(phi) - amp / (w * w) * (np.sin(arg) - np.sin(phi))
        )
        return pos, vel, acc, jerk

    def _eval(self, t):
        k = np.clip(np.searchsorted(self._br, t, side="right") - 1, 0, len(self._cf) - 1)
        return self._seg(self._cf[k], self._s0[k], self._v0[k], t - self._br[k])


@dataclass(frozen=True)
class ModifiedTrapezoid(_PiecewiseAccel):
    """Modified trapezoidal law: sinusoidal acceleration ramps over T/8, constant plateaus.

    a = A sin(4 pi tau) on [0, 1/8], A on [1/8, 3/8], A cos(4 pi (tau - 3/8)) on [3/8, 5/8],
    -A on [5/8, 7/8], -A cos(4 pi (tau - 7/8)) on [7/8, 1]. C_v = 2, C_a = A ~ 4.888.
    """

    name: str = field(default="modified_trapezoid", init=False)

    def __post_init__(self) -> None:
        w = 4.0 * math.pi
        h = math.pi / 2.0
        self._setup(
            [0.0, 0.125, 0.375, 0.625, 0.875, 1.0],
            [(0, 0, 1, w, 0), (1, 0, 0, 0, 0), (0, 0, 1, w, h), (-1, 0, 0, 0, 0), (0, 0, 1, w, -h)],
        )

    @property
    def c_v(self) -> float:
        return float(self._eval(np.asarray(0.5))[1])

    @property
    def c_a(self) -> float:
        return float(self._cf[1, 0])          # plateau value A

    @property
    def c_j(self) -> float:
        return float(self._cf[1, 0] * 4.0 * math.pi)


@dataclass(frozen=True)
class DoubleS(_PiecewiseAccel):
    """Symmetric double-S (trapezoidal acceleration, constant-jerk ramps), normalised.

    Parameters in units of T: ``t_a`` the acceleration phase (= deceleration phase,
    0 < t_a <= 1/2, cruise 1 - 2 t_a) and ``t_j`` each jerk ramp (0 < t_j <= t_a / 2).
    Closed forms: C_v = 1 / (1 - t_a), C_a = C_v / (t_a - t_j), C_j = C_a / t_j.
    The default t_a = 4/9, t_j = 8/99 gives C_v = 1.8, C_a = 4.95, the ratios of every
    two-winch bench move of thesis 5.2 (control.md 4.2, an assumption about the unnamed law).
    """

    t_a: float = 4.0 / 9.0
    t_j: float = 8.0 / 99.0
    name: str = field(default="double_s", init=False)

    def __post_init__(self) -> None:
        ta, tj = float(self.t_a), float(self.t_j)
        if not (math.isfinite(ta) and math.isfinite(tj)):
            raise MotionLawError("DoubleS: t_a and t_j must be finite")
        if not 0.0 < ta <= 0.5:
            raise MotionLawError(f"DoubleS: t_a = {ta} must lie in (0, 0.5] (units of T)")
        if not 0.0 < tj <= ta / 2.0 + 1e-15:
            raise MotionLawError(f"DoubleS: t_j = {tj} must lie in (0, t_a/2 = {ta / 2.0}]")
        tj = min(tj, ta / 2.0)
        j = 1.0
        self._setup(
            [0.0, tj, ta - tj, ta, 1.0 - ta, 1.0 - ta + tj, 1.0 - tj, 1.0],
            [
                (0, j, 0, 0, 0), (j * tj, 0, 0, 0, 0), (j * tj, -j, 0, 0, 0), (0, 0, 0, 0, 0),
                (0, -j, 0, 0, 0), (-j * tj, 0, 0, 0, 0), (-j * tj, j, 0, 0, 0),
            ],
        )

    @property
    def c_v(self) -> float:
        return 1.0 / (1.0 - self.t_a)

    @property
    def c_a(self) -> float:
        return self.c_v / (self.t_a - self.t_j)

    @property
    def c_j(self) -> float:
        return self.c_a / self.t_j

    @classmethod
    def from_peaks(
        cls, h: float, v_peak: float, a_peak: float, jerk_fraction: float = 2.0 / 11.0
    ) -> tuple[DoubleS, float]:
        """Double-S and duration T whose stroke h peaks exactly at v_peak and a_peak -> (law, T).

        The shape is fixed by ``jerk_fraction`` = t_j / t_a (2/11 is the bench law); then
        C_a / C_v^2 = h a / v^2 = (1 - t_a) / (t_a (1 - q)) gives t_a, and T = C_v h / v.
        Needs h a / v^2 >= 1 / (1 - q) (else v_peak cannot be reached with a cruise >= 0).
        """
        for name, val in (("h", h), ("v_peak", v_peak), ("a_peak", a_peak)):
            _positive(name, val, "DoubleS.from_peaks")
        q = float(jerk_fraction)
        if not 0.0 < q <= 0.5:
            raise MotionLawError(f"DoubleS.from_peaks: jerk_fraction = {q} must lie in (0, 0.5]")
        ratio = h * a_peak / v_peak**2
        if ratio * (1.0 - q) < 1.0:
            raise MotionLawError(
                f"DoubleS.from_peaks: stroke {h} m too short to reach {v_peak} m/s at {a_peak} m/s^2"
                f" (needs >= {v_peak**2 / (a_peak * (1.0 - q)):.4f} m)"
            )
        ta = 1.0 / (1.0 + ratio * (1.0 - q))
        law = cls(ta, q * ta)
        return law, law.c_v * h / v_peak

    @classmethod
    def time_optimal(cls, h: float, v_max: float, a_max: float, j_max: float) -> tuple[DoubleS, float]:
        """Minimum-time rest-to-rest double-S for stroke h under v/a/j limits -> (law, T).

        Biagiotti and Melchiorri 3.4 with v0 = v1 = 0: first assume v_max and a_max are
        reached; drop the cruise if h is too short, then the constant-acceleration phase.
        """
        for name, val in (("h", h), ("v_max", v_max), ("a_max", a_max), ("j_max", j_max)):
            _positive(name, val, "DoubleS.time_optimal")
        if v_max * j_max >= a_max**2:
            tj = a_max / j_max
            ta = tj + v_max / a_max
        else:
            tj = math.sqrt(v_max / j_max)
            ta = 2.0 * tj
        tv = h / v_max - ta
        if tv < 0.0:
            tv = 0.0
            if h >= 2.0 * a_max**3 / j_max**2:
                tj = a_max / j_max
                ta = tj / 2.0 + math.sqrt((tj / 2.0) ** 2 + h / a_max)
            else:
                tj = (h / (2.0 * j_max)) ** (1.0 / 3.0)
                ta = 2.0 * tj
        total = 2.0 * ta + tv
        if not (math.isfinite(total) and ta / total > 0.0 and tj / total > 0.0):   # phases lost to underflow
            raise MotionLawError(
                f"DoubleS.time_optimal: limits v_max = {v_max:g}, a_max = {a_max:g}, j_max = {j_max:g} for a "
                f"{h:g} m stroke give phases too unequal to represent (T = {total:.3g} s)"
            )
        return cls(ta / total, min(tj / total, ta / total / 2.0)), total


#: The two-winch bench law (control.md 4.2): C_v = 1.8, C_a = 4.95.
BENCH_LAW = DoubleS(4.0 / 9.0, 8.0 / 99.0)

LAWS: dict[str, type[MotionLaw]] = {
    "poly345": Polynomial345,
    "poly4567": Polynomial4567,
    "cycloidal": Cycloidal,
    "modified_trapezoid": ModifiedTrapezoid,
    "double_s": DoubleS,
}


def make_law(name: str) -> MotionLaw:
    """A law by name (double_s gets the bench parameters)."""
    if not isinstance(name, str) or name not in LAWS:
        raise MotionLawError(f"unknown motion law {name!r}; have {sorted(LAWS)}")
    return LAWS[name]()
