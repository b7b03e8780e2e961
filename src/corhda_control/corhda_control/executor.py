"""Plan executor: planned trajectories + force plans, played back to back at the 1 ms period.

A plan is a :class:`TrajectoryPlan` (poses, IK lengths, length rates and accelerations per
1 ms sample, from the trajectory node) plus a :class:`ForcePlan` with the same ``plan_id``
(tensions per sample, per-sample feasibility and the force-controlled cables per sample, from
the force-distribution node). Rules:

- plans start in arrival order, each one right after the previous (back to back);
- sample 0 of a plan is its initial state: it must equal the held reference (within
  ``start_tolerance_m`` on every cable length) and is not replayed; the tick that starts a
  plan from hold outputs its sample 1 after an announcement: for ``start_notice_ticks`` ticks the
  executor still outputs the hold (the plan's sample 0 is its pose) while :meth:`PlanExecutor.path_position`
  counts up from -start_notice_ticks to 0 on the plan's path, so a drive side whose stream ends
  during the notice starts the plan on the very tick the executor does or, starved longer than its
  extrapolation, has latched its stop by then. A plan queued behind another starts on the tick that
  outputs the other's last sample (the same pose: its sample 0, :meth:`PlanExecutor.path_position`
  (0, 1)) and outputs its sample 1 on the next, so no tick between two plans is off a plan (the
  drive side, extrapolating there, carries on along the plans' drive paths, not along a hold);
- a plan never starts without its force plan: a missing force plan is waited for
  ``force_plan_timeout_s`` (holding) and the plan is then rejected; an infeasible force plan
  rejects the plan at once, with the FD's reason and the first infeasible samples;
- when idle the executor holds the last pose with v = a = 0 and the hold FD tensions: from
  ``hold_fd(pose)`` if the caller supplied one (e.g. corhda_fd.hold_distribution), else the
  last force-plan sample (the FD at rest when the plan ends at rest);
- :meth:`PlanExecutor.stop` is a controlled stop along the path: the plan time s is slowed
  with ds/dt falling linearly from 1 to 0 in ``stop_time_s`` (l_dot = L'(s) s_dot,
  l_ddot = L''(s) s_dot^2 + L'(s) s_ddot), then the pose reached is held; tensions during the
  stop are the plan's at s (their dynamic part is then approximate). Queued plans are aborted.

Bounded by design (issue 12): at most ``max_queue`` queued trajectories, at most ``max_queue``
force plans waiting without their trajectory (the oldest goes first: a flood of force plans
whose trajectories were refused cannot fill memory), and at most ``max_events`` undrained
events (:meth:`PlanExecutor.pop_events`; the oldest go first and are counted in
``dropped_events``; a caller that drains every tick never reaches the bound).

The model terms (theta, FE_set, feed-forward, torque) of a plan are computed once when both
halves are present (batched over samples x cables); a tick only indexes rows.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .hce import FeedforwardTerms, ModelFeedforward, free_cable_length
from .pretension import floor_lift, scheduled_tensions
from .smoothing import gaussian_smooth


class PlanError(ValueError):
    """A malformed plan (the message names the field)."""


def _arr(name: str, a, shape: tuple[int, ...], dtype=float) -> np.ndarray:
    out = np.asarray(a, dtype=dtype)
    if out.shape != shape:
        raise PlanError(f"{name}: shape {out.shape}, expected {shape}")
    if dtype is float and not np.all(np.isfinite(out)):
        raise PlanError(f"{name}: contains non-finite values")
    return out


#: the rest FD of a plan's drive path is solved every this many samples (interpolated between)
REST_FD_EVERY = 10


def rest_terms(ff: ModelFeedforward, tr: TrajectoryPlan, tensions_n: np.ndarray, ee: str | None
               ) -> tuple[np.ndarray, np.ndarray]:
    """(model angle, FE_set) of every plan pose at rest: the hold FD of the pose (gravity only,
    lifted by the pretension floor like the hold), what the drive side's stop along the path
    brakes towards (DrivePath.static_position_counts). Where the FD at rest is infeasible the
    plan's own tensions are taken."""
    from corhda_fd.force_distribution import plan_distribution

    n = tr.num_samples
    idx = np.unique(np.r_[np.arange(0, n, REST_FD_EVERY), n - 1])
    rest = np.asarray(tensions_n, dtype=float)[idx]
    try:
        fd = plan_distribution(ff.robot, tr.poses[idx], None, None, ee=ee)
    except ValueError:
        fd = None       # no 6-DOF force distribution (the two-winch bench): the plan's tensions at rest
    if fd is not None:
        fd_rest = np.asarray(fd.tensions_n, dtype=float)
        ok = np.asarray(fd.feasible, dtype=bool) & np.all(np.isfinite(fd_rest), axis=1)
        rest = np.where(ok[:, None], fd_rest, rest)
    p = ff.params
    if p.pretension_floor_n > 0.0:
        rest = floor_lift(ff.robot, tr.poses[idx], rest, p.pretension_floor_n, p.pretension_cap_margin_n)
    f = np.stack([np.interp(np.arange(n), idx, rest[:, j]) for j in range(rest.shape[1])], axis=1)
    z = np.zeros_like(f)
    t = ff.compute(tr.lengths_m, z, z, f, along_plan=False)
    return t.theta_counts, t.fe_set_counts


#: rows of the previous plan a plan queued behind it sees (:func:`lead_stretch`): the pretension
#: lift of its last rows needs ~5 pretension smoothing times (20 ms) of plan before them
LEAD_ROWS = 128


def _lifted(ff: ModelFeedforward, period_s: float, tr: TrajectoryPlan, tensions_n: np.ndarray) -> np.ndarray:
    p = ff.params
    if p.pretension_margin_n > 0.0 or p.pretension_floor_n > 0.0:
        return scheduled_tensions(ff.robot, tr.poses, tr.accels_mps2, tensions_n, p.pretension_margin_n,
                                  p.pretension_accel_ref_mps2, p.pretension_smoothing_s, period_s,
                                  floor_n=p.pretension_floor_n, cap_margin_n=p.pretension_cap_margin_n)
    return tensions_n


def lead_stretch(ff: ModelFeedforward, period_s: float, prev: tuple[TrajectoryPlan, ForcePlan]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(raw elastic stretch (K, m) of the previous plan's last rows as it runs, the smoothed stretch it
    commands on its last row (m,)): recomputed from its last :data:`LEAD_ROWS` rows as submitted (the
    same lift and smoothing there as for the whole plan), a pure function of the previous plan."""
    tr, fp = prev
    k = min(tr.num_samples, LEAD_ROWS)
    tail = dataclasses.replace(tr, poses=tr.poses[-k:], lengths_m=tr.lengths_m[-k:], rates_mps=tr.rates_mps[-k:],
                               accels_mps2=tr.accels_mps2[-k:])
    f = _lifted(ff, period_s, tail, fp.tensions_n[-k:])
    raw = f * free_cable_length(ff.robot, tail.lengths_m) / ff.params.axial_stiffness_n
    sigma = ff.params.stretch_smoothing_s / ff.params.period_s
    end = gaussian_smooth(raw, sigma, axis=0)[-1] if sigma > 0.0 else raw[-1]
    return raw, end


def prepare_plan(ff: ModelFeedforward, period_s: float, tr: TrajectoryPlan, fp: ForcePlan, ee: str | None = None,
                 lead: tuple[TrajectoryPlan, ForcePlan] | None = None) -> tuple[ForcePlan, FeedforwardTerms]:
    """The plan as it will run (:meth:`PlanExecutor.prepare`): a module-level function of picklable
    arguments, so that it also runs in another process. ``ee`` is the end-effector of the rest FD
    of the drive path (:func:`rest_terms`). ``lead``: the plan (as submitted) this one is queued
    behind, back to back (:meth:`PlanExecutor.lead_for`); the planned stretch then starts from the
    one the previous plan commands at the join, its smoothing seeing across it (None: from hold)."""
    fp = dataclasses.replace(fp, tensions_n=_lifted(ff, period_s, tr, fp.tensions_n))
    lead_s = None
    if lead is not None and ff.params.elastic_correction and ff.params.stretch_smoothing_s > 0.0:
        lead_s = lead_stretch(ff, period_s, lead)
    terms = ff.compute(tr.lengths_m, tr.rates_mps, tr.accels_mps2, fp.tensions_n, lead_stretch_m=lead_s)
    theta_rest, fe_rest = rest_terms(ff, tr, fp.tensions_n, ee)
    return fp, dataclasses.replace(terms, theta_rest_counts=theta_rest, fe_rest_counts=fe_rest)


@dataclass(frozen=True)
class TrajectoryPlan:
    """Planned trajectory, one row per 1 ms sample; lengths are IK lengths (ik.lengths_m)."""

    plan_id: str
    poses: np.ndarray            # (N, 6) [px, py, pz, ex, ey, ez]
    lengths_m: np.ndarray        # (N, m)
    rates_mps: np.ndarray        # (N, m) l_dot
    accels_mps2: np.ndarray      # (N, m) l_ddot

    @staticmethod
    def build(plan_id: str, poses, lengths_m, rates_mps, accels_mps2) -> TrajectoryPlan:
        lengths = np.asarray(lengths_m, dtype=float)
        if lengths.ndim != 2 or lengths.shape[0] < 1:
            raise PlanError(f"lengths_m: expected (N, m) with N >= 1, got shape {lengths.shape}")
        n, m = lengths.shape
        return TrajectoryPlan(
            plan_id=str(plan_id),
            poses=_arr("poses", poses, (n, 6)),
            lengths_m=_arr("lengths_m", lengths, (n, m)),
            rates_mps=_arr("rates_mps", rates_mps, (n, m)),
            accels_mps2=_arr("accels_mps2", accels_mps2, (n, m)),
        )

    @property
    def num_samples(self) -> int:
        return self.lengths_m.shape[0]


@dataclass(frozen=True)
class ForcePlan:
    """Force plan of one trajectory: tensions, feasibility and FC cables per sample."""

    plan_id: str
    tensions_n: np.ndarray       # (N, m)
    feasible: np.ndarray         # (N,) bool
    fc_mask: np.ndarray          # (N, m) bool: force-controlled cables per sample
    reason: str = ""             # the FD node's reason when infeasible

    @staticmethod
    def build(plan_id: str, tensions_n, feasible, fc_mask, reason: str = "") -> ForcePlan:
        t = np.asarray(tensions_n, dtype=float)
        if t.ndim != 2 or t.shape[0] < 1:
            raise PlanError(f"tensions_n: expected (N, m) with N >= 1, got shape {t.shape}")
        n, m = t.shape
        return ForcePlan(
            plan_id=str(plan_id),
            tensions_n=_arr("tensions_n", t, (n, m)),
            feasible=_arr("feasible", np.broadcast_to(np.asarray(feasible, dtype=bool), (n,)), (n,), bool),
            fc_mask=_arr("fc_mask", np.broadcast_to(np.asarray(fc_mask, dtype=bool), (n, m)), (n, m), bool),
            reason=str(reason),
        )


def fc_mask_from_pairs(pair_index, pairs: Sequence[Sequence[int]], num_cables: int) -> np.ndarray:
    """(N,) index into ``pairs`` (1-based cable numbers, e.g. ((5, 6), (7, 8))) -> (N, m) mask.

    An index of -1 means no force-controlled cable for that sample.
    """
    idx = np.atleast_1d(np.asarray(pair_index, dtype=int))
    table = np.zeros((len(pairs) + 1, num_cables), dtype=bool)
    for j, pr in enumerate(pairs):
        for c in pr:
            if not 1 <= c <= num_cables:
                raise PlanError(f"pairs: cable number {c} outside 1..{num_cables}")
            table[j, c - 1] = True
    if np.any((idx < -1) | (idx >= len(pairs))):
        raise PlanError(f"pair_index: values must be in -1..{len(pairs) - 1}")
    return table[idx]


@dataclass
class Reference:
    """What the controller tracks at one tick (arrays (m,))."""

    theta_counts: np.ndarray
    fe_set_counts: np.ndarray
    ff_counts_per_s: np.ndarray
    torque_nm: np.ndarray
    est_offset_n: np.ndarray
    est_per_count_n: np.ndarray
    tensions_n: np.ndarray
    lengths_m: np.ndarray
    rates_mps: np.ndarray
    accels_mps2: np.ndarray
    fc_mask: np.ndarray
    pose: np.ndarray
    plan_id: str | None
    sample: int
    moving: bool


@dataclass(frozen=True)
class PlanEvent:
    """Plan status change, drained by the node for its plan-status topic."""

    plan_id: str
    status: str                  # queued | started | finished | rejected | aborted | stopped
    reason: str
    tick: int


class _Bound:
    """A plan with both halves and its precomputed model terms."""

    __slots__ = ("traj", "force", "terms", "n")

    def __init__(self, traj: TrajectoryPlan, force: ForcePlan, terms: FeedforwardTerms) -> None:
        self.traj, self.force, self.terms = traj, force, terms
        self.n = traj.num_samples

    def row(self, k: int, moving: bool) -> Reference:
        t, f, tr = self.terms, self.force, self.traj
        return Reference(t.theta_counts[k], t.fe_set_counts[k], t.ff_counts_per_s[k], t.torque_nm[k],
                         t.est_offset_n[k], t.est_per_count_n[k], f.tensions_n[k], tr.lengths_m[k],
                         tr.rates_mps[k], tr.accels_mps2[k], f.fc_mask[k], tr.poses[k], tr.plan_id, k, moving)


HoldFd = Callable[[np.ndarray], np.ndarray]


class PlanExecutor:
    """Holds plans by id and plays them back to back; see the module docstring."""

    def __init__(self, feedforward: ModelFeedforward, period_s: float, start_tolerance_m: float,
                 force_plan_timeout_s: float, stop_time_s: float, hold_fd: HoldFd | None = None,
                 max_queue: int = 16, max_events: int = 1024, start_notice_ticks: int = 0,
                 prepare_timeout_s: float | None = None) -> None:
        self.ff = feedforward
        self.start_notice_ticks = int(start_notice_ticks)
        # external preparation: how long a plan with both halves waits for it (default: as a force plan)
        self.prepare_timeout_ticks = int(math.ceil((force_plan_timeout_s if prepare_timeout_s is None
                                                    else prepare_timeout_s) / period_s))
        self.m = feedforward.m
        self.period = float(period_s)
        self.start_tolerance = float(start_tolerance_m)
        self.force_timeout_ticks = int(math.ceil(force_plan_timeout_s / period_s))
        self.stop_time = float(stop_time_s)
        self.hold_fd = hold_fd
        self.max_queue = int(max_queue)
        self.trajectories: dict[str, TrajectoryPlan] = {}
        self.force_plans: dict[str, ForcePlan] = {}
        self.queue: deque[str] = deque()
        self.prepared: dict[str, tuple[ForcePlan, FeedforwardTerms]] = {}   # prepare() results by plan id
        self.events: deque[PlanEvent] = deque(maxlen=int(max_events))
        self.dropped_events = 0
        self.tick_count = 0
        self._active: _Bound | None = None
        #: the active plan as submitted (the lead of a plan queued behind it, :meth:`lead_for`)
        self._active_raw: tuple[TrajectoryPlan, ForcePlan] | None = None
        self._k = 0
        self._stopping = False
        self._phase = 0.0
        self._rate = 1.0
        self._stop_reason = ""
        self._wait_ticks = 0
        #: True: a plan starts only once :attr:`prepared` holds its prepare() result (computed beside
        #: the loop, the realtime node); it waits holding meanwhile, rejected after the force plan timeout
        #: (one wait for the force plan and the preparation)
        self.external_prepare = False
        #: the end-effector of the rest FD of the drive paths (prepare_plan); None: the robot's default
        self.ee: str | None = None
        self._hold: Reference | None = None
        self._current: Reference | None = None

    # ------------------------------------------------------------------ hold reference
    def set_hold(self, pose, ik_lengths_m, tensions_n, fc_mask) -> Reference:
        """Set the idle reference: pose, IK lengths, hold-FD tensions and FC cables (v = a = 0).
        The hold FD is lifted by the constant pretension floor (`pretension_floor_n`), as every plan's
        ends are, so a plan starts and ends on its hold."""
        pose = _arr("pose", pose, (6,))
        lengths = _arr("ik_lengths_m", ik_lengths_m, (self.m,))
        tensions = _arr("tensions_n", tensions_n, (self.m,))
        mask = _arr("fc_mask", fc_mask, (self.m,), bool)
        p = self.ff.params
        if p.pretension_floor_n > 0.0:
            tensions = floor_lift(self.ff.robot, pose, tensions, p.pretension_floor_n, p.pretension_cap_margin_n)
        z = np.zeros(self.m)
        t = self.ff.compute(lengths, z, z, tensions)
        self._hold = Reference(t.theta_counts, t.fe_set_counts, t.ff_counts_per_s, t.torque_nm, t.est_offset_n,
                               t.est_per_count_n, tensions,
                               lengths, z, z, mask, pose, None, 0, False)
        if self._active is None:
            self._current = self._hold
        return self._hold

    @property
    def hold(self) -> Reference | None:
        return self._hold

    @property
    def current(self) -> Reference | None:
        return self._current

    @property
    def active_plan_id(self) -> str | None:
        return None if self._active is None else self._active.traj.plan_id

    @property
    def moving(self) -> bool:
        return self._active is not None

    @property
    def stopping(self) -> bool:
        return self._stopping

    @property
    def active(self) -> _Bound | None:
        """The executing plan (trajectory, force plan as it runs, model terms), None when holding."""
        return self._active

    def path_position(self) -> tuple[float, float]:
        """Where the reference of this tick is on the active plan: (sample, fractional; rate, plan
        samples per tick: 1 along the plan, falling to 0 in a controlled stop). (0, 0) when holding."""
        if self._active is None:
            return 0.0, 0.0
        if self._stopping:
            return self._phase, self._rate
        return float(self._k), 1.0

    # ------------------------------------------------------------------ plan input
    def _event(self, plan_id: str, status: str, reason: str = "") -> None:
        if len(self.events) == self.events.maxlen:
            self.dropped_events += 1
        self.events.append(PlanEvent(plan_id, status, reason, self.tick_count))

    def pop_events(self) -> list[PlanEvent]:
        ev = list(self.events)
        self.events.clear()
        return ev

    def _drop(self, plan_id: str) -> None:
        self.trajectories.pop(plan_id, None)
        self.force_plans.pop(plan_id, None)
        self.prepared.pop(plan_id, None)
        try:
            self.queue.remove(plan_id)
        except ValueError:
            pass

    def _reject(self, plan_id: str, reason: str) -> None:
        self._drop(plan_id)
        self._event(plan_id, "rejected", reason)

    def _check_force(self, plan_id: str) -> bool:
        """Validate a present force plan against its trajectory; reject if unusable."""
        fp = self.force_plans.get(plan_id)
        tr = self.trajectories.get(plan_id)
        if fp is None or tr is None:
            return True
        if fp.tensions_n.shape != tr.lengths_m.shape:
            self._reject(plan_id, f"force plan has shape {fp.tensions_n.shape}, "
                                  f"trajectory {tr.lengths_m.shape}")
            return False
        if not np.all(fp.feasible):
            bad = np.flatnonzero(~fp.feasible)
            head = ", ".join(str(int(i)) for i in bad[:5]) + (" ..." if bad.size > 5 else "")
            why = f": {fp.reason}" if fp.reason else ""
            self._reject(plan_id, f"force plan infeasible at {bad.size} sample(s) [{head}]{why}")
            return False
        return True

    def submit_trajectory(self, plan: TrajectoryPlan) -> bool:
        """Queue a planned trajectory; returns False (and a 'rejected' event) if refused."""
        if plan.lengths_m.shape[1] != self.m:
            self._event(plan.plan_id, "rejected", f"trajectory has {plan.lengths_m.shape[1]} cables, "
                                                  f"robot {self.m}")
            return False
        if plan.plan_id in self.trajectories or plan.plan_id == self.active_plan_id:
            self._event(plan.plan_id, "rejected", "duplicate plan id")
            return False
        if len(self.queue) >= self.max_queue:
            self._event(plan.plan_id, "rejected", f"plan queue full ({self.max_queue})")
            return False
        self.trajectories[plan.plan_id] = plan
        self.queue.append(plan.plan_id)
        if not self._check_force(plan.plan_id):
            return False
        self._event(plan.plan_id, "queued")
        return True

    def submit_force_plan(self, plan: ForcePlan) -> bool:
        """Store a force plan (before or after its trajectory); False if it rejected the plan."""
        if plan.tensions_n.shape[1] != self.m:
            self._reject(plan.plan_id, f"force plan has {plan.tensions_n.shape[1]} cables, robot {self.m}")
            return False
        if plan.plan_id == self.active_plan_id:
            return True  # already running with its force plan
        self.force_plans.pop(plan.plan_id, None)      # a newer copy goes to the end (the newest)
        self.force_plans[plan.plan_id] = plan
        orphans = [pid for pid in self.force_plans if pid not in self.trajectories]
        for pid in orphans[:max(len(orphans) - self.max_queue, 0)]:
            del self.force_plans[pid]
        return self._check_force(plan.plan_id)

    def prepare_failed(self, plan_id: str, reason: str) -> None:
        """The prepare() run beside the loop failed: the queued plan is rejected with the reason."""
        if plan_id in self.queue:
            self._reject(plan_id, f"plan preparation failed: {reason}")

    def cancel_queued(self, reason: str) -> None:
        for pid in list(self.queue):
            self._drop(pid)
            self._event(pid, "aborted", reason)
        self.force_plans.clear()
        self.prepared.clear()

    # ------------------------------------------------------------------ execution
    def next_prepared(self) -> tuple[str, ForcePlan, FeedforwardTerms] | None:
        """(plan id, force plan as it will run, model terms) of the plan queued next, once it is
        prepared (both halves here); None otherwise. Without external preparation it is prepared
        here, ahead of its start (a pure function of the plan: the same result as at the start)."""
        if not self.queue:
            return None
        pid = self.queue[0]
        pre = self.prepared.get(pid)
        if pre is None and not self.external_prepare:
            tr, fp = self.trajectories.get(pid), self.force_plans.get(pid)
            if tr is None or fp is None:
                return None
            pre = self.prepared[pid] = self.prepare(tr, fp, self.lead_for(pid))
        return None if pre is None else (pid, pre[0], pre[1])

    def lead_for(self, pid: str) -> tuple[TrajectoryPlan, ForcePlan] | None:
        """The plan (as submitted) that queued plan ``pid`` will start behind, back to back: the one
        queued before it, or the running plan if ``pid`` is next (None: it starts from hold, or the
        previous plan's force plan is not in yet). The ``lead`` of :func:`prepare_plan`."""
        if pid not in self.queue:
            return None
        i = self.queue.index(pid)
        if i > 0:
            prev = self.queue[i - 1]
            tr, fp = self.trajectories.get(prev), self.force_plans.get(prev)
            return None if tr is None or fp is None else (tr, fp)
        return self._active_raw if self._active is not None and not self._stopping else None

    def prepare(self, tr: TrajectoryPlan, fp: ForcePlan, lead: tuple[TrajectoryPlan, ForcePlan] | None = None
                ) -> tuple[ForcePlan, FeedforwardTerms]:
        """The plan as it will run: the force plan with its scheduled pretension and the model terms,
        batched. A pure function of the plan and its ``lead`` (:meth:`lead_for`; no executor state is
        touched), so a caller may run it ahead of time, in another thread, and hand the result in
        through :attr:`prepared`; otherwise it runs when the plan starts."""
        return prepare_plan(self.ff, self.period, tr, fp, self.ee, lead)

    def _try_start(self, lead: tuple[TrajectoryPlan, ForcePlan] | None = None) -> None:
        pid = self.queue[0]
        tr = self.trajectories[pid]
        fp = self.force_plans.get(pid)
        # holding while the force plan, then (external_prepare) its preparation, is waited for
        missing = "force plan missing" if fp is None else (
            "plan not prepared" if self.external_prepare and pid not in self.prepared else "")
        if missing:
            self._wait_ticks += 1
            limit = self.force_timeout_ticks if fp is None else self.prepare_timeout_ticks
            if self._wait_ticks > limit:
                self._reject(pid, f"{missing} after {limit * self.period:.3f} s")
                self._wait_ticks = 0
            return
        self._wait_ticks = 0
        hold = self._current
        dev = np.abs(tr.lengths_m[0] - hold.lengths_m)
        worst = int(np.argmax(dev))
        if dev[worst] > self.start_tolerance:
            self._reject(pid, f"plan starts {dev[worst] * 1e3:.2f} mm away from the held pose on cable "
                              f"{worst + 1} (tolerance {self.start_tolerance * 1e3:.2f} mm)")
            return
        self.queue.popleft()
        del self.trajectories[pid]
        del self.force_plans[pid]
        pre = self.prepared.pop(pid, None)
        raw = (tr, fp)
        fp, terms = pre if pre is not None else self.prepare(tr, fp, lead)
        self._active = _Bound(tr, fp, terms)
        self._active_raw = raw
        self._k = 0
        self._stopping = False
        self._event(pid, "started")

    def _finish(self, status: str, reason: str = "") -> None:
        b = self._active
        k = self._k
        pose = b.traj.poses[k]
        tensions = b.force.tensions_n[k]
        if self.hold_fd is not None:
            tensions = np.asarray(self.hold_fd(pose), dtype=float)
        self._active = None
        self._stopping = False
        self.set_hold(pose, b.traj.lengths_m[k], tensions, b.force.fc_mask[k])
        self._event(b.traj.plan_id, status, reason)

    def stop(self, reason: str) -> None:
        """Controlled stop along the path (see module docstring); aborts queued plans."""
        self.cancel_queued(f"controller stop: {reason}")
        if self._active is not None and not self._stopping and self._k <= 0:
            pid = self._active.traj.plan_id     # announced, not moving yet: nothing to brake, back to hold
            self._active = None
            self._event(pid, "stopped", reason)
            return
        if self._active is not None and not self._stopping:
            self._stopping = True
            self._phase = float(self._k)
            self._rate = 1.0
            self._stop_reason = reason

    def _stop_row(self) -> Reference:
        b = self._active
        d_rate = self.period / self.stop_time
        self._rate = max(self._rate - d_rate, 0.0)
        self._phase = min(self._phase + self._rate, b.n - 1.0)
        i0 = int(self._phase)
        i1 = min(i0 + 1, b.n - 1)
        w = self._phase - i0
        tr, fp = b.traj, b.force

        def lerp(a: np.ndarray) -> np.ndarray:
            return (1.0 - w) * a[i0] + w * a[i1]

        lengths, rates, accels, tensions = (lerp(tr.lengths_m), lerp(tr.rates_mps), lerp(tr.accels_mps2),
                                            lerp(fp.tensions_n))
        pose = lerp(tr.poses)
        rate_dot = -1.0 / self.stop_time if self._rate > 0.0 else 0.0
        rates_t = rates * self._rate
        accels_t = accels * self._rate**2 + rates * rate_dot
        t = self.ff.compute(lengths, rates_t, accels_t, tensions)
        mask = fp.fc_mask[i0] if w < 0.5 else fp.fc_mask[i1]
        done = self._rate <= 0.0 or self._phase >= b.n - 1.0
        ref = Reference(t.theta_counts, t.fe_set_counts, t.ff_counts_per_s, t.torque_nm, t.est_offset_n,
                        t.est_per_count_n, tensions, lengths, rates_t, accels_t, mask, pose, tr.plan_id, i0, True)
        if done:
            if self.hold_fd is not None:
                tensions = np.asarray(self.hold_fd(pose), dtype=float)
            pid = tr.plan_id
            self._active = None
            self._stopping = False
            self.set_hold(pose, lengths, tensions, mask)
            self._event(pid, "stopped", self._stop_reason)
        return ref

    def tick(self, allow_start: bool = True) -> Reference:
        """Advance one period and return the reference for this tick."""
        if self._hold is None:
            raise RuntimeError("PlanExecutor: no hold reference; call set_hold(pose, ...) first")
        self.tick_count += 1
        if self._active is None and allow_start and self.queue:
            self._try_start()
            if self._active is not None:
                self._k = -self.start_notice_ticks    # from hold: announced ahead (path samples < 0)
        b = self._active
        if b is None:
            self._current = self._hold
            return self._hold
        if self._stopping:
            self._current = self._stop_row()
            return self._current
        self._k += 1
        if self._k <= 0:
            # announced, not yet moving: still the hold (its FD, FC pair and gains: the plan takes over
            # on its first moving tick, as without a notice); only the drive path label says what comes
            self._current = self._hold
            return self._current
        if self._k >= b.n - 1:
            self._k = b.n - 1
            ref = b.row(self._k, True)
            lead = self._active_raw
            self._finish("finished")
            self._current = ref
            if allow_start and self.queue:
                self._try_start(lead)         # back to back: the next plan starts here, at its sample 0
            return ref
        self._current = b.row(self._k, True)
        return self._current
