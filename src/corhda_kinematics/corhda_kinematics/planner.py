"""Pick-and-place cycle planner (issue [S2]; thesis 4.1, Figs. 4.3/4.4).

One plan is one full cycle, sampled at the control period (1 ms):

    approach -> descend_pick -> dwell_pick -> lift_pick -> transfer -> descend_place
    -> dwell_place -> lift_place

It starts from the end state of the last accepted plan (or the held pose) and ends at rest
above the place pose. Every motion segment is a rest-to-rest point-to-point move with a
normalised law of :mod:`motion_laws` (s' = s'' = 0 at both ends), so the plan, and any
chain of plans, is continuous in pose, velocity and acceleration; the boundaries are at
rest. A start state that is not at rest is rejected (plans never end moving).

Geometry of a segment. Pick and place poses are poses of the pick point P, offset from O'
by ``geometry.pick_offset_m`` (P' in the EE frame): P = O' + R P'. During a segment P
moves on a straight line and the EE rotates about P along the geodesic between the
segment's end orientations (constant axis): R(s) = exp(s theta) R0, theta =
log(R1 R0^T) in the fixed frame. Hence omega = theta s_dot, omega_dot = theta s_ddot and
O' = P - R P', O'_dot = P_dot - omega x (R P'), O'_ddot = P_ddot - omega_dot x (R P') -
omega x (omega x R P'). Descend and lift keep the orientation and move along the tool
axis -R P' / |P'| (for R = I: straight up, +y) by the lift height; approach and
transfer interpolate the orientation (tilted picks, the EE cone of thesis 4.2).

Blending (``blend`` in [0, 1), default 0) overlaps the vertical moves with the adjacent
horizontal ones; the segments are superposed, which stays C2 and cuts the corners.

Timing. Either a cycle time (the motion time is split over the segments as T_k ~
sqrt(h_k), which gives every segment the same peak acceleration C_a h_k / T_k^2 under the
same law) or v/a/j limits on the effective stroke h_k = max(|dP|, r_rot |theta|) (per
segment: the time-optimal double-S, or the shortest duration of the given law). With both,
the cycle time is used and the limits are checked.

Requests are validated before anything is produced (:class:`PlanningError`): finite
inputs, positive times, P inside the task boxes, a plan of at most :data:`MAX_PLAN_SAMPLES`
samples (bounded BEFORE any array is allocated: a huge cycle time, dwell or tiny v/a/j
limits are rejected naming the argument, not answered with a MemoryError), and every
sample of the path through :func:`ik.check_poses` (frame box, singular wrap, straight
length, cable interference).

Errors. :class:`PlanningError` (a ``ValueError``) is THE exception for "this request
cannot be planned": every rejection of request values by :func:`plan_pick_and_place`
(poses, start state, times, limits, law, lift, blend) raises it with a one-line reason,
including the motion-law and IK errors met while planning (wrapped, the original chained
as ``__cause__``). A caller turning requests into verdicts (the trajectory node: REJECTED
with the reason) catches ``PlanningError`` only; anything else is a programming error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ik import InverseKinematicsError, check_poses, inverse_kinematics, length_accelerations, length_rates
from .motion_laws import BENCH_LAW, DoubleS, MotionLaw, MotionLawError
from .rotation import cross, exp_so3, log_so3, rotation_matrix, rotation_to_euler

PHASES = (
    "approach", "descend_pick", "dwell_pick", "lift_pick", "transfer", "descend_place", "dwell_place", "lift_place",
)
#: smallest radius used to turn a rotation into an equivalent stroke (m); the pick offset
#: |P'| is used when larger (O' travels |P'| theta when the EE turns about P).
MIN_ROTATION_RADIUS_M = 0.1
#: twist/accel norms below these count as "at rest" for a start state.
REST_TOL = 1e-9
MAX_LIFT_M = 0.5
#: longest plan (s). A CORHDA cycle is 0.6 s (100 picks/min) and the trajectory node accepts
#: cycle times up to 60 s; a longer "cycle" is a unit error or a stalled request, not a pick.
MAX_PLAN_DURATION_S = 60.0
#: most samples one plan may have: 60 s at the 1 ms control period leaves room for a finer
#: period on short plans (the derivative tests plan at 10 us). Memory grows with the samples
#: (~2 kB each for the plan, its validation and the cable profiles) and so does the
#: TrajectoryChunk message. Both bounds are checked before any array is allocated.
MAX_PLAN_SAMPLES = 200_001

# ---------------------------------------------------------------------------------------
# Thesis benchmark cycle (thesis 4.1, L902-932): one full cycle (bins -> conveyor -> back)
# in 0.6 s, peaks 8.6 m/s and 228 m/s^2 at the EE, 8.3 m/s and 234 m/s^2 on the cables,
# force-feasible with EE-1 (f'_min = 30 N, f_max = 350 N, L923). The path and the law exist
# only in Figs. 4.3/4.4, so they are CHOSEN here (assumption, reasoning in docs/kinematics.md
# "Benchmark cycle" and docs/task_layout.md):
#  * R = I throughout (L902); P travels the path (L907);
#  * place: the centre of the conveyor box in x and z (x = 0.60, z = 1.10) at its top,
#    y = 1.00 m (900 mm belt + 100 mm, the tallest product); also the trajectory node's
#    default place pose;
#  * pick: the bin point farthest from the place (L902): a far bottom corner of bin 1,
#    (0.30, 0.90, 0.50) (its mirror x = 0.90 in bin 2 is equally far); 678 mm from the place;
#  * lift 100 mm (the bin depth) along the tool axis (+y for R = I);
#  * law: a double-S with the jerk/acceleration-phase ratio of the two-winch bench law
#    (t_j / t_a = 2/11, control.md 4.2), its t_a and duration fitted by DoubleS.from_peaks
#    so that the transfer (and the return approach, same stroke) peaks at exactly 8.6 m/s
#    and 228 m/s^2; every segment gets the same peak acceleration (T_k ~ sqrt(h_k)) and the
#    dwell at pick and place fills the rest of the 0.6 s (about 79 ms each);
#  * the cable peaks then come out at ~8.46 m/s and ~225 m/s^2 (thesis 8.3 and 234: +1.9 %
#    and -3.7 %), tensions 30-284 N on every sample (EE-1, f'_min 30 N, f_max 350 N);
#    straight-segment cycles between the far bin corners and the conveyor box give at most
#    ~228 m/s^2 on the cables whatever the place point or jerk fraction (docs/kinematics.md),
#    so the thesis ratio 234/228 is not reached.
# ---------------------------------------------------------------------------------------
BENCHMARK_CYCLE_S = 0.6
BENCHMARK_LIFT_M = 0.10
BENCHMARK_EE_PEAKS = (8.6, 228.0)       # m/s, m/s^2 (L902, L912)
BENCHMARK_CABLE_PEAKS = (8.3, 234.0)    # m/s, m/s^2 (L921)
BENCHMARK_JERK_FRACTION = 2.0 / 11.0    # t_j / t_a of the bench law (4T/9, 8T/99)
BENCHMARK_PICK_P = (0.30, 0.90, 0.50, 0.0, 0.0, 0.0)     # P pose, bin 1 far bottom corner
BENCHMARK_PLACE_P = (0.60, 1.00, 1.10, 0.0, 0.0, 0.0)    # P pose, conveyor centre, top
#: relative tolerance used by the tests when comparing with the thesis peaks
BENCHMARK_TOLERANCE = 0.05


class PlanningError(ValueError):
    """A plan request is rejected; the message says why. Nothing is produced."""


@dataclass(frozen=True)
class MotionLimits:
    """Limits on the effective stroke of a segment (P path plus r_rot * rotation angle)."""

    v_max_mps: float
    a_max_mps2: float
    j_max_mps3: float = 2.0e4

    def __post_init__(self) -> None:
        for name in ("v_max_mps", "a_max_mps2", "j_max_mps3"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0.0):
                raise PlanningError(f"limits.{name} = {val!r} must be finite and > 0")


@dataclass(frozen=True)
class PlanState:
    """EE state at a plan boundary: O' pose [p, eps], twist [p_dot, omega], accel [p_ddot, omega_dot]."""

    pose: np.ndarray
    twist: np.ndarray
    accel: np.ndarray

    @classmethod
    def at_rest(cls, pose) -> PlanState:
        return cls(np.asarray(pose, dtype=float).copy(), np.zeros(6), np.zeros(6))


@dataclass(frozen=True)
class PlanSegment:
    label: str
    t_start_s: float
    duration_s: float
    stroke_m: float          # |dP|
    rotation_rad: float      # |theta|
    effective_m: float       # max(|dP|, r_rot |theta|)


@dataclass(frozen=True)
class Plan:
    """A sampled pick-and-place cycle (O' poses; P = O' + R P')."""

    t: np.ndarray             # (N,) s, 0 .. >= duration_s at the control period
    pose: np.ndarray          # (N, 6) O' pose [p, eps]
    twist: np.ndarray         # (N, 6) [p_dot, omega]
    accel: np.ndarray         # (N, 6) [p_ddot, omega_dot]
    phase: np.ndarray         # (N,) phase labels (PHASES)
    pick_point: np.ndarray    # (N, 3) P position
    pick_point_velocity: np.ndarray      # (N, 3)
    pick_point_acceleration: np.ndarray  # (N, 3)
    pick_pose: np.ndarray     # (6,) O' pose at the pick
    place_pose: np.ndarray    # (6,) O' pose at the place
    pick_pose_p: np.ndarray   # (6,) requested P pose at the pick
    place_pose_p: np.ndarray  # (6,) requested P pose at the place
    segments: tuple[PlanSegment, ...]
    duration_s: float
    period_s: float
    law_name: str

    @property
    def num_samples(self) -> int:
        return self.t.shape[0]

    @property
    def start_state(self) -> PlanState:
        return PlanState(self.pose[0].copy(), self.twist[0].copy(), self.accel[0].copy())

    @property
    def end_state(self) -> PlanState:
        return PlanState(self.pose[-1].copy(), self.twist[-1].copy(), self.accel[-1].copy())

    def peaks(self) -> dict[str, float]:
        """Peak speed/acceleration of O' and of P and peak angular rates."""
        return {
            "ee_speed_mps": float(np.max(np.linalg.norm(self.twist[:, :3], axis=1))),
            "ee_accel_mps2": float(np.max(np.linalg.norm(self.accel[:, :3], axis=1))),
            "p_speed_mps": float(np.max(np.linalg.norm(self.pick_point_velocity, axis=1))),
            "p_accel_mps2": float(np.max(np.linalg.norm(self.pick_point_acceleration, axis=1))),
            "omega_radps": float(np.max(np.linalg.norm(self.twist[:, 3:], axis=1))),
            "omega_dot_radps2": float(np.max(np.linalg.norm(self.accel[:, 3:], axis=1))),
        }


@dataclass(frozen=True)
class CableProfiles:
    """Cable lengths, rates and accelerations along a plan (IK, Eqs. 2.15, 2.34, 2.35)."""

    lengths_m: np.ndarray     # (N, m)
    rates_mps: np.ndarray     # (N, m)
    accels_mps2: np.ndarray   # (N, m)

    def peaks(self) -> dict[str, float]:
        return {
            "cable_speed_mps": float(np.max(np.abs(self.rates_mps))),
            "cable_accel_mps2": float(np.max(np.abs(self.accels_mps2))),
        }


#: samples per block of the batched IK in :func:`cable_profiles` (bounds its working memory)
PROFILE_BLOCK = 4096


def cable_profiles(plan: Plan, geometry) -> CableProfiles:
    """Cable lengths l, l_dot = J v and l_ddot = J v_dot + J_dot v along the plan (batched IK,
    in blocks of :data:`PROFILE_BLOCK` samples)."""
    out = []
    for a in range(0, plan.num_samples, PROFILE_BLOCK):
        sl = slice(a, a + PROFILE_BLOCK)
        ik = inverse_kinematics(geometry, plan.pose[sl])
        out.append((ik.lengths_m, length_rates(ik, plan.twist[sl]),
                    length_accelerations(ik, geometry, plan.twist[sl], plan.accel[sl])))
    return CableProfiles(*(np.concatenate(parts) for parts in zip(*out, strict=True)))


# ---------------------------------------------------------------------------------------


def _vec(x, n: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise PlanningError(f"{name}: not numeric ({exc})") from None
    if arr.shape != (n,):
        raise PlanningError(f"{name}: expected {n} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise PlanningError(f"{name}: non-finite value in {arr.tolist()}")
    return arr


def _nonneg(x, name: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise PlanningError(f"{name}: expected a number, got {x!r}") from None
    if not math.isfinite(v) or v < 0.0:
        raise PlanningError(f"{name} = {v} must be finite and >= 0")
    return v


def _in_boxes(point: np.ndarray, boxes) -> bool:
    return any(bool(np.all(point >= b.min_m - 1e-12) and np.all(point <= b.max_m + 1e-12)) for b in boxes)


@dataclass(frozen=True)
class _Waypoint:
    p: np.ndarray        # P position
    rot: np.ndarray      # (3, 3)


def plan_pick_and_place(
    robot,
    pick_pose,
    place_pose,
    *,
    start: PlanState | np.ndarray | None = None,
    dwell_pick_s: float = 0.05,
    dwell_place_s: float = 0.05,
    cycle_time_s: float | None = None,
    limits: MotionLimits | None = None,
    lift_height_m: float = 0.10,
    law: MotionLaw | None = None,
    lift_direction: str = "tool",
    blend: float = 0.0,
    require_task_boxes: bool = True,
    validate_path: bool = True,
) -> Plan:
    """Plan one pick-and-place cycle sampled at ``robot.period_s``.

    ``pick_pose`` / ``place_pose`` are P poses [x, y, z, ex, ey, ez]. ``start`` is the end
    state of the last accepted plan or the held O' pose (default: ``robot.home_pose``, the
    pose held when idle). Give ``cycle_time_s`` (law default: the bench double-S) or
    ``limits`` (law default: time-optimal double-S per segment), or both (cycle time used,
    limits checked). ``lift_direction``: "tool" (along -R P', the tool axis) or "vertical" (+y).
    Raises :class:`PlanningError` naming the problem before producing anything (and before
    allocating: at most :data:`MAX_PLAN_SAMPLES` samples).
    """
    try:
        return _plan_pick_and_place(
            robot, pick_pose, place_pose, start=start, dwell_pick_s=dwell_pick_s, dwell_place_s=dwell_place_s,
            cycle_time_s=cycle_time_s, limits=limits, lift_height_m=lift_height_m, law=law,
            lift_direction=lift_direction, blend=blend, require_task_boxes=require_task_boxes,
            validate_path=validate_path,
        )
    except (MotionLawError, InverseKinematicsError) as exc:   # one exception type for "cannot be planned"
        raise PlanningError(str(exc)) from exc


def _longest_plan_s(dt: float) -> float:
    return min(MAX_PLAN_DURATION_S, (MAX_PLAN_SAMPLES - 1) * dt)


def _too_long(what: str, seconds: float, dt: float, fix: str) -> PlanningError:
    return PlanningError(
        f"{what} -> a plan of {seconds:.4g} s ({seconds / dt + 1:.4g} samples at the {dt * 1e3:g} ms control "
        f"period); plans are limited to {_longest_plan_s(dt):g} s (MAX_PLAN_DURATION_S = {MAX_PLAN_DURATION_S:g} s, "
        f"MAX_PLAN_SAMPLES = {MAX_PLAN_SAMPLES}): {fix}"
    )


def _min_duration(h: float, limits: MotionLimits) -> float:
    """Lower bound on a rest-to-rest move of stroke h under each limit alone (no law built yet):
    cruise h/v, bang-bang 2 sqrt(h/a), pure jerk cbrt(32 h/j)."""
    return max(h / limits.v_max_mps, 2.0 * math.sqrt(h / limits.a_max_mps2), (32.0 * h / limits.j_max_mps3) ** (1 / 3))


def _plan_pick_and_place(
    robot, pick_pose, place_pose, *, start, dwell_pick_s, dwell_place_s, cycle_time_s, limits, lift_height_m,
    law, lift_direction, blend, require_task_boxes, validate_path,
) -> Plan:
    geometry = robot.geometry
    dt = float(robot.period_s)
    pick_p = _vec(pick_pose, 6, "pick_pose")
    place_p = _vec(place_pose, 6, "place_pose")
    d_pick = _nonneg(dwell_pick_s, "dwell_pick_s")
    d_place = _nonneg(dwell_place_s, "dwell_place_s")
    longest = _longest_plan_s(dt)
    for name, val in (("dwell_pick_s", d_pick), ("dwell_place_s", d_place), ("dwell_pick_s + dwell_place_s",
                                                                           d_pick + d_place)):
        if val > longest:
            raise _too_long(f"{name} = {val:g} s", val, dt, "shorten the dwell")
    lift = _nonneg(lift_height_m, "lift_height_m")
    if lift > MAX_LIFT_M:
        raise PlanningError(f"lift_height_m = {lift} exceeds {MAX_LIFT_M} m")
    if cycle_time_s is None and limits is None:
        raise PlanningError("give cycle_time_s or limits (or both)")
    if cycle_time_s is not None:
        cycle = _nonneg(cycle_time_s, "cycle_time_s")
        if cycle > longest:
            raise _too_long(f"cycle_time_s = {cycle:g} s", cycle, dt, "give a shorter cycle time")
        if cycle <= d_pick + d_place:
            raise PlanningError(
                f"cycle_time_s = {cycle} leaves no motion time after the dwells ({d_pick} + {d_place} s)"
            )
    if limits is not None and not isinstance(limits, MotionLimits):
        raise PlanningError("limits: expected a MotionLimits")
    blend = _nonneg(blend, "blend")
    if blend >= 1.0:
        raise PlanningError(f"blend = {blend} must lie in [0, 1)")
    if lift_direction not in ("tool", "vertical"):
        raise PlanningError(f"lift_direction: expected 'tool' or 'vertical', got {lift_direction!r}")
    for name, pose in (("pick_pose", pick_p), ("place_pose", place_p)):
        if abs(math.cos(pose[4])) < 1e-3:
            raise PlanningError(f"{name}: ey = {pose[4]:.4f} rad is at the Euler singularity (cos ey = 0)")
    if require_task_boxes:
        boxes = tuple(robot.bins) + tuple(robot.conveyor)
        if not boxes:
            raise PlanningError("robot has no task boxes (task.bins / task.conveyor); pass require_task_boxes=False")
        for name, pose in (("pick_pose", pick_p), ("place_pose", place_p)):
            if not _in_boxes(pose[:3], boxes):
                raise PlanningError(f"{name}: P {pose[:3].tolist()} is outside every task box (bins, conveyor)")
    for name, pose in (("pick_pose", pick_p), ("place_pose", place_p)):
        if np.any(pose[:3] < geometry.frame_min_m) or np.any(pose[:3] > geometry.frame_max_m):
            raise PlanningError(f"{name}: P {pose[:3].tolist()} is outside the frame box")

    offset = np.asarray(geometry.pick_offset_m, dtype=float)
    off_norm = float(np.linalg.norm(offset))
    r_rot = max(off_norm, MIN_ROTATION_RADIUS_M)

    def up(rot: np.ndarray) -> np.ndarray:
        if lift_direction == "vertical" or off_norm == 0.0:
            return np.array([0.0, 1.0, 0.0])
        return -(rot @ offset) / off_norm

    r_pick = rotation_matrix(pick_p[3:])
    r_place = rotation_matrix(place_p[3:])
    w_pick = _Waypoint(pick_p[:3], r_pick)
    w_place = _Waypoint(place_p[:3], r_place)
    w_pick_up = _Waypoint(pick_p[:3] + lift * up(r_pick), r_pick)
    w_place_up = _Waypoint(place_p[:3] + lift * up(r_place), r_place)

    if start is None:
        home = getattr(robot, "home_pose", None)
        if home is None:        # no held pose known: start above the place pose (closed cycle)
            home = np.concatenate([w_place_up.p - r_place @ offset, place_p[3:]])
        start_state = PlanState.at_rest(home)
    elif isinstance(start, PlanState):
        start_state = PlanState(
            _vec(start.pose, 6, "start.pose"), _vec(start.twist, 6, "start.twist"), _vec(start.accel, 6, "start.accel")
        )
    else:
        start_state = PlanState.at_rest(_vec(start, 6, "start"))
    if np.linalg.norm(start_state.twist) > REST_TOL or np.linalg.norm(start_state.accel) > REST_TOL:
        raise PlanningError(
            "start state is not at rest (|twist| = "
            f"{np.linalg.norm(start_state.twist):.3g}, |accel| = {np.linalg.norm(start_state.accel):.3g}); "
            "plans start from the end state of the last accepted plan, which is at rest"
        )
    start_reasons = check_poses(geometry, start_state.pose).reasons[0]
    if start_reasons:
        raise PlanningError(f"start pose rejected: {'; '.join(start_reasons)}")
    r_start = rotation_matrix(start_state.pose[3:])
    w_start = _Waypoint(start_state.pose[:3] + r_start @ offset, r_start)

    moves = [
        ("approach", w_start, w_pick_up),
        ("descend_pick", w_pick_up, w_pick),
        ("dwell_pick", None, d_pick),
        ("lift_pick", w_pick, w_pick_up),
        ("transfer", w_pick_up, w_place_up),
        ("descend_place", w_place_up, w_place),
        ("dwell_place", None, d_place),
        ("lift_place", w_place, w_place_up),
    ]
    # strokes
    geo = []
    for label, a, b in moves:
        if a is None:
            geo.append((label, None, None, 0.0, 0.0, 0.0))
            continue
        dp = b.p - a.p
        theta = log_so3(b.rot @ a.rot.T)
        stroke, ang = float(np.linalg.norm(dp)), float(np.linalg.norm(theta))
        geo.append((label, dp, theta, stroke, ang, max(stroke, r_rot * ang)))

    base_law = BENCH_LAW if law is None else law
    is_motion = [g[1] is not None for g in geo]
    n_moves = len(moves)
    # overlapping neighbours when blending: the vertical moves with the horizontal ones
    blend_pairs = ((0, 1), (3, 4), (4, 5))
    seg_laws: list[MotionLaw] = [base_law] * n_moves
    if cycle_time_s is not None:
        roots = [math.sqrt(g[5]) if mv else 0.0 for g, mv in zip(geo, is_motion, strict=True)]
        total = sum(roots) - blend * sum(min(roots[i], roots[j]) for i, j in blend_pairs)
        if total <= 0.0:
            raise PlanningError("nothing to move: start, pick and place coincide and the lift height is 0")
        scale = (cycle - d_pick - d_place) / total
        durations = [scale * rt for rt in roots]
    else:
        lower = [_min_duration(g[5], limits) if mv else 0.0 for g, mv in zip(geo, is_motion, strict=True)]
        if sum(lower) + d_pick + d_place > longest:
            k = int(np.argmax(lower))
            raise _too_long(
                f"limits (v_max_mps = {limits.v_max_mps:g}, a_max_mps2 = {limits.a_max_mps2:g}, j_max_mps3 = "
                f"{limits.j_max_mps3:g}; {geo[k][0]} alone >= {lower[k]:.4g} s)",
                sum(lower) + d_pick + d_place, dt, "raise the limits",
            )
        durations = []
        for g, mv in zip(geo, is_motion, strict=True):
            h = g[5]
            if not mv or h == 0.0:
                durations.append(0.0)
            elif law is None:
                lw, dur = DoubleS.time_optimal(h, limits.v_max_mps, limits.a_max_mps2, limits.j_max_mps3)
                durations.append(dur)
                seg_laws[len(durations) - 1] = lw
            else:
                durations.append(law.duration_for_limits(h, limits.v_max_mps, limits.a_max_mps2, limits.j_max_mps3))
    durations[2], durations[6] = d_pick, d_place
    if cycle_time_s is not None and limits is not None:
        for k, g in enumerate(geo):
            dur = durations[k]
            if not is_motion[k] or dur == 0.0:
                continue
            h = g[5]
            v, a, j = base_law.c_v * h / dur, base_law.c_a * h / dur**2, base_law.c_j * h / dur**3
            if v > limits.v_max_mps * (1 + 1e-9) or a > limits.a_max_mps2 * (1 + 1e-9):
                raise PlanningError(
                    f"cycle_time_s = {cycle} too short for the limits: {g[0]} needs {v:.2f} m/s, {a:.1f} m/s^2"
                    f" (limits {limits.v_max_mps} m/s, {limits.a_max_mps2} m/s^2)"
                )
            if j > limits.j_max_mps3 * (1 + 1e-9):
                raise PlanningError(f"cycle_time_s = {cycle} too short for the jerk limit: {g[0]} needs {j:.0f} m/s^3")
    overlap = [0.0] * n_moves            # overlap of segment k with segment k + 1
    for i, j in blend_pairs:
        overlap[i] = blend * min(durations[i], durations[j])
    starts = np.zeros(n_moves)
    for k in range(1, n_moves):
        starts[k] = starts[k - 1] + durations[k - 1] - overlap[k - 1]
    duration = float(starts[-1] + durations[-1])
    n_samples = int(math.ceil(duration / dt - 1e-9)) + 1 if duration <= 2.0 * longest else MAX_PLAN_SAMPLES + 1
    if n_samples > MAX_PLAN_SAMPLES or duration > MAX_PLAN_DURATION_S * (1 + 1e-12):
        what = "cycle_time_s" if cycle_time_s is not None else "limits"
        raise _too_long(what, duration, dt, "shorten the cycle or raise the limits")
    t = np.arange(n_samples) * dt

    # superposition of rest-to-rest segments (each holds s = 0 before and s = 1 after itself)
    p_pos = np.broadcast_to(w_start.p, (n_samples, 3)).copy()
    p_vel = np.zeros((n_samples, 3))
    p_acc = np.zeros((n_samples, 3))
    rot = np.broadcast_to(w_start.rot, (n_samples, 3, 3)).copy()
    omega = np.zeros((n_samples, 3))
    omega_dot = np.zeros((n_samples, 3))
    phase = np.full(n_samples, PHASES[0], dtype="<U16")
    segments = []
    for k in range(n_moves):
        dur = durations[k]
        label = moves[k][0]
        segments.append(PlanSegment(label, float(starts[k]), float(dur), geo[k][3], geo[k][4], geo[k][5]))
        if dur <= 0.0:
            continue
        phase[t >= starts[k] - 1e-12] = label
        if not is_motion[k]:
            continue
        prof = seg_laws[k].evaluate((t - starts[k]) / dur)
        dp, theta = geo[k][1], geo[k][2]
        p_pos += prof.s[:, None] * dp
        p_vel += (prof.ds / dur)[:, None] * dp
        p_acc += (prof.dds / dur**2)[:, None] * dp
        if geo[k][4] > 0.0:          # rotating segments never overlap each other
            rot = exp_so3(prof.s[:, None] * theta) @ rot
            omega += (prof.ds / dur)[:, None] * theta
            omega_dot += (prof.dds / dur**2)[:, None] * theta
    r_off = rot @ offset                                  # R P' (N, 3)
    o_pos = p_pos - r_off
    w_x_r = cross(omega, r_off)
    o_vel = p_vel - w_x_r
    o_acc = p_acc - cross(omega_dot, r_off) - cross(omega, w_x_r)
    eps = rotation_to_euler(rot)
    # keep the Euler angles continuous (no 2 pi jumps) along the plan and equal to the
    # start pose's own angles at t = 0 (plan boundaries continuous in the pose vector too)
    eps = np.unwrap(eps, axis=0)
    eps += 2.0 * np.pi * np.round((start_state.pose[3:] - eps[0]) / (2.0 * np.pi))
    pose = np.concatenate([o_pos, eps], axis=1)
    twist = np.concatenate([o_vel, omega], axis=1)
    accel = np.concatenate([o_acc, omega_dot], axis=1)

    if validate_path:
        chk = check_poses(geometry, pose)
        bad = chk.first_failure()
        if bad is not None:
            n, why = bad
            raise PlanningError(f"path rejected at t = {t[n]:.3f} s ({phase[n]}): {'; '.join(why)}")

    pick_o = np.concatenate([pick_p[:3] - r_pick @ offset, pick_p[3:]])
    place_o = np.concatenate([place_p[:3] - r_place @ offset, place_p[3:]])
    return Plan(
        t=t, pose=pose, twist=twist, accel=accel, phase=phase,
        pick_point=p_pos, pick_point_velocity=p_vel, pick_point_acceleration=p_acc,
        pick_pose=pick_o, place_pose=place_o, pick_pose_p=pick_p, place_pose_p=place_p,
        segments=tuple(segments), duration_s=duration, period_s=dt,
        law_name=base_law.name if (law is not None or cycle_time_s is not None) else "double_s_time_optimal",
    )


def benchmark_law() -> tuple[DoubleS, float, float]:
    """(law, transfer duration T, dwell) of the benchmark cycle (see the BENCHMARK_* constants)."""
    h = float(np.linalg.norm(np.subtract(BENCHMARK_PLACE_P[:3], BENCHMARK_PICK_P[:3])))
    law, t_transfer = DoubleS.from_peaks(h, *BENCHMARK_EE_PEAKS, jerk_fraction=BENCHMARK_JERK_FRACTION)
    t_vertical = t_transfer * math.sqrt(BENCHMARK_LIFT_M / h)       # same peak acceleration
    dwell = (BENCHMARK_CYCLE_S - 2.0 * t_transfer - 4.0 * t_vertical) / 2.0
    return law, t_transfer, dwell


def benchmark_cycle(robot, **overrides) -> Plan:
    """The thesis benchmark cycle: one full cycle in 0.6 s (100 picks/min), EE peaks 8.6 m/s, 228 m/s^2.

    Pick/place, lift, law and dwell as in the BENCHMARK_* constants (reasoning there and in
    docs/kinematics.md); starts and ends at rest above the place pose (a closed cycle).
    ``overrides`` are passed to :func:`plan_pick_and_place`.
    """
    law, _, dwell = benchmark_law()
    offset = np.asarray(robot.geometry.pick_offset_m, dtype=float)
    above_place = np.asarray(BENCHMARK_PLACE_P[:3]) + [0.0, BENCHMARK_LIFT_M, 0.0] - offset     # R = I
    kwargs = dict(
        start=PlanState.at_rest(np.concatenate([above_place, np.zeros(3)])),
        cycle_time_s=BENCHMARK_CYCLE_S, lift_height_m=BENCHMARK_LIFT_M, law=law,
        dwell_pick_s=dwell, dwell_place_s=dwell,
    )
    kwargs.update(overrides)
    return plan_pick_and_place(robot, BENCHMARK_PICK_P, BENCHMARK_PLACE_P, **kwargs)
