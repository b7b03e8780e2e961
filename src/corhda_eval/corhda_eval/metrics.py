"""Run metrics of the thesis (Eqs. 5.1-5.5) and of the pick-and-place cycle (pure numpy).

Arrays are (N, m): N samples, m cables (index i = cable i+1). Samples that are NaN in an
input are left out per cable (n_s counts the valid samples of each cable). Indices with no
sample to average (e.g. id4 with no sample below f_min) are 0, as the thesis prints them
(Tables 5.4-5.8: id4 = 0 where id3 = 0); indices with no valid sample at all are NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# PlanStatus.status values (corhda_msgs/msg/PlanStatus.msg)
ACCEPTED, REJECTED, EXECUTING, DONE, ABORTED = 1, 2, 3, 4, 5


def _as_2d(name: str, a) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be (N, m) samples x cables, got shape {arr.shape}")
    return arr


def _mean(sums: np.ndarray, counts: np.ndarray, empty: float) -> np.ndarray:
    out = np.full(sums.shape, empty, dtype=float)
    np.divide(sums, counts, out=out, where=counts > 0)
    return out


@dataclass(frozen=True)
class TensionIndices:
    """Per-cable indices (m,) of Eqs. 5.1-5.5 over one window."""

    n_samples: np.ndarray   # valid samples n_s per cable
    id1_n: np.ndarray       # Eq. 5.1 mean |f_act - f_des| [N] (NaN without desired tensions)
    id2_pct: np.ndarray     # Eq. 5.2 mean |f_act - f_des| / f_des * 100 [%]
    id3_pct: np.ndarray     # Eq. 5.3 (n_sMin + n_sMax) / n_s * 100 [%]
    id4_n: np.ndarray       # Eq. 5.4 mean deficit f_min - f_act over the n_sMin samples [N]
    id5_n: np.ndarray       # Eq. 5.5 mean excess f_act - f_max over the n_sMax samples [N]
    n_below: np.ndarray     # n_sMin
    n_above: np.ndarray     # n_sMax


def force_error_indices(f_act, f_des) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 5.1-5.2: id1 = sum |f_act - f_des| / n_s [N]; id2 = sum |f_act - f_des| / f_des / n_s * 100.

    Returns (id1 (m,), id2 (m,), n_s (m,)). Samples with f_des <= 0 (no meaningful relative
    error) are left out of id2 only.
    """
    fa, fd = _as_2d("f_act", f_act), _as_2d("f_des", f_des)
    if fa.shape != fd.shape:
        raise ValueError(f"f_act {fa.shape} and f_des {fd.shape} must have the same shape")
    valid = np.isfinite(fa) & np.isfinite(fd)
    err = np.where(valid, np.abs(fa - fd), 0.0)
    n = valid.sum(axis=0)
    id1 = _mean(err.sum(axis=0), n, np.nan)
    rel_ok = valid & (fd > 0)
    rel = np.zeros_like(err)
    np.divide(err, fd, out=rel, where=rel_ok)
    id2 = _mean(rel.sum(axis=0), rel_ok.sum(axis=0), np.nan) * 100.0
    return id1, id2, n


def pooled_id2(f_act, f_des, mask) -> float:
    """Eq. 5.2 pooled over the (sample, cable) entries of ``mask`` (e.g. every force-controlled
    entry of a run) [%]: mean |f_act - f_des| / f_des * 100."""
    fa, fd = _as_2d("f_act", f_act), _as_2d("f_des", f_des)
    sel = np.asarray(mask, dtype=bool) & (fd > 0)
    if fa.shape != fd.shape or sel.shape != fa.shape:
        raise ValueError(f"f_act {fa.shape}, f_des {fd.shape} and mask {sel.shape} must have the same shape")
    return float(np.mean(np.abs(fa[sel] - fd[sel]) / fd[sel]) * 100.0) if sel.any() else float("nan")


def masked_id2(f_act, f_des, mask) -> np.ndarray:
    """Eq. 5.2 per cable over the samples where ``mask`` (N, m) is set (e.g. where that cable is
    force-controlled) [%]; NaN for a cable with no such sample."""
    fa, fd = _as_2d("f_act", f_act), _as_2d("f_des", f_des)
    sel = np.asarray(mask, dtype=bool) & (fd > 0) & np.isfinite(fa) & np.isfinite(fd)
    if fa.shape != fd.shape or sel.shape != fa.shape:
        raise ValueError(f"f_act {fa.shape}, f_des {fd.shape} and mask {sel.shape} must have the same shape")
    rel = np.zeros_like(fa)
    np.divide(np.abs(fa - fd), fd, out=rel, where=sel)
    return _mean(rel.sum(axis=0), sel.sum(axis=0), np.nan) * 100.0


def limit_indices(f_act, f_min: float, f_max: float):
    """Eqs. 5.3-5.5 over the measured tensions.

    id3 = (n_sMin + n_sMax) / n_s * 100; id4 = sum_{n_sMin} (f_min - f_act) / n_sMin;
    id5 = sum_{n_sMax} (f_act - f_max) / n_sMax (the thesis prints n_sMin as the upper limit of
    the sum in Eq. 5.5, a typo: control.md §4.0). Returns (id3, id4, id5, n_below, n_above, n_s).
    """
    if not f_max > f_min:
        raise ValueError(f"f_max ({f_max}) must be greater than f_min ({f_min})")
    fa = _as_2d("f_act", f_act)
    valid = np.isfinite(fa)
    below = valid & (fa < f_min)
    above = valid & (fa > f_max)
    n = valid.sum(axis=0)
    n_below, n_above = below.sum(axis=0), above.sum(axis=0)
    id3 = _mean((n_below + n_above).astype(float), n, np.nan) * 100.0
    id4 = _mean(np.where(below, f_min - fa, 0.0).sum(axis=0), n_below, 0.0)
    id5 = _mean(np.where(above, fa - f_max, 0.0).sum(axis=0), n_above, 0.0)
    id4[n == 0] = np.nan
    id5[n == 0] = np.nan
    return id3, id4, id5, n_below, n_above, n


def tension_indices(f_act, f_des, f_min: float, f_max: float) -> TensionIndices:
    """Eqs. 5.1-5.5 per cable; f_des None -> id1/id2 NaN (no desired force, like the IKC/NC tests)."""
    id3, id4, id5, nb, na, n = limit_indices(f_act, f_min, f_max)
    if f_des is None:
        nan = np.full(n.shape, np.nan)
        id1, id2 = nan, nan.copy()
    else:
        id1, id2, _ = force_error_indices(f_act, f_des)
    return TensionIndices(n, id1, id2, id3, id4, id5, nb, na)


def sample_durations(t_s) -> np.ndarray:
    """Duration each sample stands for: t[k+1] - t[k]; the last one gets the median period."""
    t = np.asarray(t_s, dtype=float).ravel()
    if t.size == 0:
        return t
    if t.size == 1:
        return np.zeros(1)
    d = np.diff(t)
    if np.any(d < 0):
        raise ValueError("sample times must be non-decreasing")
    return np.append(d, np.median(d))


def time_below(t_s, f_act, f_min: float) -> np.ndarray:
    """Time [s] each cable spends below f_min (sum of the durations of the samples below)."""
    fa = _as_2d("f_act", f_act)
    dur = sample_durations(t_s)
    if dur.shape[0] != fa.shape[0]:
        raise ValueError(f"t_s has {dur.shape[0]} samples, f_act {fa.shape[0]}")
    below = np.isfinite(fa) & (fa < f_min)
    return (below * dur[:, None]).sum(axis=0)


def min_tension(f_act) -> np.ndarray:
    """Minimum measured tension per cable [N] (NaN for a cable with no sample)."""
    fa = _as_2d("f_act", f_act)
    out = np.full(fa.shape[1], np.nan)
    ok = np.isfinite(fa).any(axis=0)
    out[ok] = np.nanmin(fa[:, ok], axis=0)
    return out


@dataclass(frozen=True)
class FeTracking:
    """Following-error tracking of force-controlled cables (control.md §3: FE_set vs FE_act)."""

    n_samples: np.ndarray   # (m,) samples with the cable in force control
    mean_abs: np.ndarray    # (m,) mean |FE_set - FE_act| [counts], NaN when never force-controlled
    max_abs: np.ndarray     # (m,)


def fe_tracking(fe_set, fe_act, force_mask) -> FeTracking:
    """|FE_set - FE_act| statistics over the samples where force_mask (N, m) is true."""
    fs, fa = _as_2d("fe_set", fe_set), _as_2d("fe_act", fe_act)
    mask = np.asarray(force_mask, dtype=bool)
    if mask.ndim == 1:
        mask = mask[:, None]
    if not (fs.shape == fa.shape == mask.shape):
        raise ValueError(f"fe_set {fs.shape}, fe_act {fa.shape}, force_mask {mask.shape} must match")
    mask = mask & np.isfinite(fs) & np.isfinite(fa)
    err = np.where(mask, np.abs(fs - fa), 0.0)
    n = mask.sum(axis=0)
    mx = np.where(mask, err, -np.inf).max(axis=0, initial=-np.inf)
    return FeTracking(n, _mean(err.sum(axis=0), n, np.nan), np.where(n > 0, mx, np.nan))


def position_error_mm(p_des, p_act) -> np.ndarray:
    """|p_des - p_act| per sample [mm] (positions in m, (N, 3))."""
    d, a = np.asarray(p_des, dtype=float), np.asarray(p_act, dtype=float)
    if d.shape != a.shape or d.ndim != 2 or d.shape[1] != 3:
        raise ValueError(f"p_des {d.shape} and p_act {a.shape} must both be (N, 3)")
    return np.linalg.norm(d - a, axis=1) * 1e3


def error_stats(err) -> dict[str, float]:
    e = np.asarray(err, dtype=float)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {"n": 0, "max": float("nan"), "mean": float("nan"), "rms": float("nan")}
    return {"n": int(e.size), "max": float(e.max()), "mean": float(e.mean()), "rms": float(np.sqrt(np.mean(e**2)))}


@dataclass(frozen=True)
class CycleStats:
    cycle_s: dict[int, float]     # plan_id -> DONE stamp - EXECUTING stamp [s]
    n_accepted: int
    n_rejected: int
    n_done: int
    n_aborted: int
    picks_per_min: float          # 60 n_done / (last DONE - first EXECUTING); NaN if undefined

    @property
    def mean_s(self) -> float:
        return float(np.mean(list(self.cycle_s.values()))) if self.cycle_s else float("nan")

    @property
    def min_s(self) -> float:
        return float(min(self.cycle_s.values())) if self.cycle_s else float("nan")

    @property
    def max_s(self) -> float:
        return float(max(self.cycle_s.values())) if self.cycle_s else float("nan")


def cycle_stats(plan_id, status, stamp_s) -> CycleStats:
    """Cycle times and achieved picks/min from the PlanStatus stream.

    A plan's cycle time is its first DONE stamp minus its first EXECUTING stamp. Counts are of
    distinct plan ids (REJECTED requests may carry plan_id 0: every REJECTED message counts).
    """
    pid = np.asarray(plan_id, dtype=np.int64).ravel()
    st = np.asarray(status, dtype=np.int64).ravel()
    ts = np.asarray(stamp_s, dtype=float).ravel()
    if not (pid.shape == st.shape == ts.shape):
        raise ValueError("plan_id, status and stamp_s must have the same length")
    order = np.argsort(ts, kind="stable")
    pid, st, ts = pid[order], st[order], ts[order]

    def first(code: int) -> dict[int, float]:
        out: dict[int, float] = {}
        for p, t in zip(pid[st == code], ts[st == code], strict=True):
            out.setdefault(int(p), float(t))
        return out

    started, done = first(EXECUTING), first(DONE)
    cycles = {p: done[p] - started[p] for p in done if p in started and done[p] >= started[p]}
    n_done = len(done)
    ppm = float("nan")
    if n_done and started:
        span = max(done.values()) - min(started.values())
        if span > 0:
            ppm = 60.0 * n_done / span
    accepted = {int(p) for p in pid[np.isin(st, (ACCEPTED, EXECUTING, DONE))]}
    return CycleStats(cycles, len(accepted), int((st == REJECTED).sum()), n_done,
                      len({int(p) for p in pid[st == ABORTED]}), ppm)


def late_ticks(late_commands) -> dict[str, int]:
    """DriveState.late_commands is a running count: total at the end and increase over the window."""
    lc = np.asarray(late_commands, dtype=np.int64).ravel()
    if lc.size == 0:
        return {"total": 0, "during_recording": 0}
    return {"total": int(lc[-1]), "during_recording": int(lc[-1] - lc[0])}


def percentiles(values) -> dict[str, float | int]:
    """p1/p50/p99/max and the count of a sample (NaN when empty)."""
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        return {"p1": math.nan, "p50": math.nan, "p99": math.nan, "max": math.nan, "n": 0}
    p1, p50, p99 = np.percentile(v, [1, 50, 99])
    return {"p1": float(p1), "p50": float(p50), "p99": float(p99), "max": float(v.max()), "n": int(v.size)}


def missing_ticks(ticks) -> int:
    """Ticks absent from a 1-per-tick stream (gaps in the recorded tick numbers)."""
    t = np.unique(np.asarray(ticks, dtype=np.int64).ravel())
    if t.size < 2:
        return 0
    return int((t[-1] - t[0] + 1) - t.size)
