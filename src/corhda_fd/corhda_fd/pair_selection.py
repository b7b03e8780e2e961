"""Choice of the force-controlled cable pair (thesis section 3.4, Figs. 3.12/3.14).

FD sensitivity index. The thesis uses the index sigma_ij of Mattioni et al. (its refs.
[135-137]) without giving its formula, and the papers were not available, so the index is
derived here (docs/force_distribution.md, "Pair selection"). In hybrid control (HC) the
r = 2 force-controlled (FC) cables i, j apply f_FC = (f_i, f_j) and the n = 6
position-controlled (PC) cables hold the pose. With the pose held, statics (Eq. 2.49)
splits into

    A_PC f_PC + A_FC f_FC + w_T = 0   =>   f_PC = -A_PC^-1 (w_T + A_FC f_FC),

so an error df_FC in the two force-controlled tensions propagates to the PC cables as

    df_PC = -S_ij df_FC,    S_ij = A_PC^-1 A_FC   (6 x 2, dimensionless).

sigma_ij [N] is the worst change of any PC tension when each FC tension is wrong by at
most ``fc_error_n`` (1 N by default):

    sigma_ij = fc_error_n * max_k sum_l |S_ij[k, l]|   (the infinity norm of S_ij)

("norm='2'": fc_error_n times the spectral norm, the worst 2-norm change of f_PC for a
2-norm error of fc_error_n). The pose dependence enters only through A; the index does not
depend on the wrench. sigma_ij = inf where A_PC is singular (the six PC cables cannot hold
the pose). A small sigma_ij means errors of the force loops barely disturb the achieved
FD; the thesis calls sigma < 2 N "practically acceptable" (L760).

Pair map and selector: :func:`pair_map` evaluates sigma for the configured pairs
(:mod:`corhda_fd.force_pairs`: the robot's force-pair file, or the nodes' ``force_pairs.*``
parameters) on a grid at R = I; :class:`PairSelector` assigns a pair per trajectory sample from
the side of the split plane (``split_m`` along ``split_axis``), with hysteresis of
+-hysteresis_m, and takes the side assignment from the index (:func:`side_assignment`) unless
told to trust the configured low_side_pair.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from corhda_kinematics.ik import inverse_kinematics_rot

from .force_pairs import ForcePairs, load_force_pairs
from .workspace import TaskBox, WorkspaceGrid, make_grid, task_boxes

__all__ = [
    "fd_sensitivity",
    "pair_sensitivity",
    "PairMap",
    "pair_map",
    "side_assignment",
    "PairSelector",
]


def fd_sensitivity(A: np.ndarray, pairs: Sequence[Sequence[int]], fc_error_n: float = 1.0,
                   norm: str = "inf") -> np.ndarray:
    """sigma_ij (N, P) [N] for 0-based cable pairs (P, 2) from structure matrices A (N, n, m).

    S_ij = A_PC^-1 A_FC (A_PC: the n columns not in the pair, must be square: m = n + 2).
    norm: "inf" (max PC tension change, the default) or "2" (spectral norm).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim == 2:
        A = A[None]
    n_s, n, m = A.shape
    if m - n != 2:
        raise ValueError(f"the pair index needs m - n = 2 (two force-controlled cables), got m = {m}, n = {n}")
    if norm not in ("inf", "2"):
        raise ValueError(f"norm: expected 'inf' or '2', got {norm!r}")
    pr = np.asarray(pairs, dtype=int).reshape(-1, 2)
    if np.any(pr < 0) or np.any(pr >= m) or np.any(pr[:, 0] == pr[:, 1]):
        raise ValueError(f"pairs: need two different 0-based cable indices in [0, {m}), got {pr.tolist()}")
    out = np.empty((n_s, pr.shape[0]))
    for p, (i, j) in enumerate(pr):                 # loop over pairs (few), vectorised over samples
        pc = np.array([k for k in range(m) if k not in (i, j)])
        a_pc = A[:, :, pc]
        a_fc = A[:, :, [i, j]]
        s = np.full((n_s, n, 2), np.inf)
        cond_ok = np.linalg.cond(a_pc) < 1e12
        if np.any(cond_ok):
            s[cond_ok] = np.linalg.solve(a_pc[cond_ok], a_fc[cond_ok])
        if norm == "inf":
            val = np.abs(s).sum(axis=2).max(axis=1)
        else:
            val = np.full(n_s, np.inf)
            if np.any(cond_ok):
                val[cond_ok] = np.linalg.norm(s[cond_ok], ord=2, axis=(1, 2))
        out[:, p] = fc_error_n * val
    return out


def _pairs0(robot: Any, pairs: Sequence[Sequence[int]] | None) -> np.ndarray:
    """1-based pairs (default: the robot's force-pair file) -> 0-based (P, 2)."""
    src = load_force_pairs(robot).pairs if pairs is None else pairs
    pr = np.asarray(src, dtype=int).reshape(-1, 2)
    if np.any(pr < 1) or np.any(pr > robot.num_cables):
        raise ValueError(f"pairs: cable numbers must be in 1..{robot.num_cables}, got {pr.tolist()}")
    return pr - 1


def pair_sensitivity(robot: Any, poses: np.ndarray, pairs: Sequence[Sequence[int]] | None = None,
                     fc_error_n: float = 1.0, norm: str = "inf") -> np.ndarray:
    """sigma (N, P) [N] along poses (N, 6) for 1-based pairs (default: the YAML pairs)."""
    from corhda_kinematics.ik import inverse_kinematics

    ik = inverse_kinematics(robot.geometry, poses)
    return fd_sensitivity(ik.structure_matrix, _pairs0(robot, pairs), fc_error_n, norm)


@dataclass(frozen=True)
class PairMap:
    """sigma per grid point and pair, at R = I.

    grid: points are EE origins O' when ``reference == "origin"``, pick points P otherwise.
    pairs: 1-based (P, 2); sigma_n (N, P); best (N,) index of the lowest sigma.
    """

    grid: WorkspaceGrid
    origins_m: np.ndarray
    pairs: np.ndarray
    sigma_n: np.ndarray
    best: np.ndarray
    reference: str

    def best_pair(self) -> np.ndarray:
        return self.pairs[self.best]

    def side_summary(self, split_axis: int, split_m: float) -> dict[str, Any]:
        """Fraction of points of each side (of the O' split coordinate) on which each pair is best."""
        c = self.origins_m[:, split_axis]
        out: dict[str, Any] = {}
        for side, sel in (("low", c < split_m - 1e-9), ("high", c > split_m + 1e-9)):
            if not np.any(sel):
                out[side] = {}
                continue
            out[side] = {f"{a},{b}": float(np.mean(self.best[sel] == p)) for p, (a, b) in enumerate(self.pairs)}
            out[side]["median_sigma_n"] = {f"{a},{b}": float(np.median(self.sigma_n[sel, p]))
                                           for p, (a, b) in enumerate(self.pairs)}
        return out


def pair_map(robot: Any, grid_mm: float = 20.0, boxes: Sequence[TaskBox] | None = None,
             pairs: Sequence[Sequence[int]] | None = None, reference: str = "pick",
             fc_error_n: float = 1.0, norm: str = "inf") -> PairMap:
    """sigma of every pair over a grid at R = I (default: the task boxes, bounds of P)."""
    if reference not in ("pick", "origin"):
        raise ValueError(f"reference: expected 'pick' or 'origin', got {reference!r}")
    grid = make_grid(task_boxes(robot) if boxes is None else tuple(boxes), grid_mm * 1e-3)
    pts = grid.points_m
    origins = pts - np.asarray(robot.geometry.pick_offset_m) if reference == "pick" else pts
    n = origins.shape[0]
    ik = inverse_kinematics_rot(robot.geometry, origins, np.broadcast_to(np.eye(3), (n, 3, 3)))
    pr = _pairs0(robot, pairs)
    sigma = fd_sensitivity(ik.structure_matrix, pr, fc_error_n, norm)
    return PairMap(grid, origins, pr + 1, sigma, np.argmin(sigma, axis=1), reference)


def side_assignment(robot: Any, grid_mm: float = 20.0, boxes: Sequence[TaskBox] | None = None,
                    pairs: Sequence[Sequence[int]] | None = None, force_pairs: ForcePairs | None = None,
                    ) -> tuple[tuple[int, int], tuple[int, int], dict]:
    """Which of two pairs the index prefers below and above the split plane.

    Returns (low_side_pair, high_side_pair, details): the pair that is best on the majority
    of the low-side (resp. high-side) grid points at R = I. Raises if the two sides do not
    prefer different pairs (then a split plane is the wrong model for this robot). The split plane
    comes from ``force_pairs`` (default: the robot's force-pair file).
    """
    fp = force_pairs or load_force_pairs(robot)
    pm = pair_map(robot, grid_mm, boxes, pairs)
    if pm.pairs.shape[0] != 2:
        raise ValueError(f"side assignment needs exactly two pairs, got {pm.pairs.tolist()}")
    c = pm.origins_m[:, fp.split_axis]
    low_sel = c < fp.split_m - 1e-9
    high_sel = c > fp.split_m + 1e-9
    if not (np.any(low_sel) and np.any(high_sel)):
        raise ValueError("the grid does not extend to both sides of the split plane")
    low_votes = np.bincount(pm.best[low_sel], minlength=2)
    high_votes = np.bincount(pm.best[high_sel], minlength=2)
    lo, hi = int(np.argmax(low_votes)), int(np.argmax(high_votes))
    details = {"summary": pm.side_summary(fp.split_axis, fp.split_m),
               "low_votes": low_votes.tolist(), "high_votes": high_votes.tolist(),
               "configured_low_side_pair": list(fp.low_side_pair)}
    if lo == hi:
        raise ValueError(f"pair {pm.pairs[lo].tolist()} is best on both sides of the split plane: {details}")
    return tuple(int(x) for x in pm.pairs[lo]), tuple(int(x) for x in pm.pairs[hi]), details


@dataclass(frozen=True)
class PairSelector:
    """Force-controlled pair per trajectory sample from the split plane, with hysteresis.

    low_pair is used while the split coordinate of O' is below split_m, high_pair above;
    a switch happens only once the coordinate crosses split_m +- hysteresis_m, so a path
    that dwells on or oscillates about the plane does not chatter. Pairs are 1-based.
    """

    low_pair: tuple[int, int]
    high_pair: tuple[int, int]
    split_axis: int
    split_m: float
    hysteresis_m: float

    def __post_init__(self) -> None:
        if self.split_axis not in (0, 1, 2):
            raise ValueError(f"split_axis must be 0, 1 or 2, got {self.split_axis!r}")
        if not (math.isfinite(self.hysteresis_m) and self.hysteresis_m >= 0.0):
            raise ValueError(f"hysteresis_m must be >= 0, got {self.hysteresis_m!r}")
        if tuple(self.low_pair) == tuple(self.high_pair):
            raise ValueError("low_pair and high_pair must differ")

    @classmethod
    def from_robot(cls, robot: Any, use_index: bool = True, grid_mm: float = 20.0,
                   force_pairs: ForcePairs | None = None) -> PairSelector:
        """From ``force_pairs`` (default: the robot's force-pair file); the side assignment comes
        from the index (:func:`side_assignment`) unless ``use_index=False`` (then the configured
        low_side_pair)."""
        fp = force_pairs or load_force_pairs(robot)
        if use_index:
            low, high, _ = side_assignment(robot, grid_mm, pairs=fp.pairs, force_pairs=fp)
        else:
            if len(fp.pairs) != 2:
                raise ValueError(f"need exactly two force pairs, got {fp.pairs}")
            low = tuple(fp.low_side_pair)
            high = tuple(p for p in fp.pairs if tuple(p) != low)[0]
        return cls(tuple(low), tuple(high), fp.split_axis, fp.split_m, fp.hysteresis_m)

    @property
    def pairs(self) -> tuple[tuple[int, int], tuple[int, int]]:
        return (tuple(self.low_pair), tuple(self.high_pair))

    def select_index(self, poses: np.ndarray, initial: tuple[int, int] | None = None) -> np.ndarray:
        """0 (low pair) or 1 (high pair) per sample of poses (N, 6) or O' positions (N, 3).

        The first sample takes the pair of its side (x >= split: high), or ``initial`` if
        given and the sample lies inside the hysteresis band. Vectorised (forward fill).
        """
        x = np.asarray(poses, dtype=float)
        if x.ndim == 1:
            x = x[None]
        if x.ndim != 2 or x.shape[1] not in (3, 6):
            raise ValueError(f"poses: expected (N, 6) poses or (N, 3) positions, got {x.shape}")
        c = x[:, self.split_axis]
        state = np.full(c.shape[0], -1)
        state[c > self.split_m + self.hysteresis_m] = 1
        state[c < self.split_m - self.hysteresis_m] = 0
        if state.size and state[0] < 0:
            if initial is not None:
                if tuple(initial) not in self.pairs:
                    raise ValueError(f"initial pair {initial} is not one of {self.pairs}")
                state[0] = self.pairs.index(tuple(initial))
            else:
                state[0] = 1 if c[0] >= self.split_m else 0
        idx = np.where(state >= 0, np.arange(state.size), 0)
        np.maximum.accumulate(idx, out=idx)
        return state[idx]

    def select(self, poses: np.ndarray, initial: tuple[int, int] | None = None) -> np.ndarray:
        """1-based pair (N, 2) per sample (see :meth:`select_index`)."""
        return np.asarray(self.pairs, dtype=int)[self.select_index(poses, initial)]
