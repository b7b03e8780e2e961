"""Geometry self-calibration from the robot's own redundancy (issue U4): a bundle adjustment.

With m = 8 cables and 6 DOF every static pose gives m - 6 = 2 redundant lengths: encoder
readings at N held poses, with the poses unknown, identify much of the geometry the cables'
lengths depend on; a few external pose measurements (laser tracker, camera) fix the rest.

Measurement model (one row per pose n and cable i; the caller's unstretched-length model is
affine in the geometric length, corhda_control.hce.unstretched_length(free_cable_length(l)),
so it arrives as a per-row scale s and bias b):

    y_ni = ((s_ni + q ds_ni) l_i(x_n; theta) + b_ni + q db_ni + c_i) / (1 + kappa)

``y`` the encoder reading as cable length (counts / xi), ``l`` the swivel-pulley IK length of
:func:`corhda_kinematics.ik.inverse_kinematics` (the one the controller uses), ``c_i`` the
encoder reference of cable i (a nuisance: the homing offset), ``q`` the relative change of the
cable compliance (group ``cable_compliance``: EA -> EA / (1 + q), with ds, db the stretch terms
the caller's model gives), ``kappa`` the relative drum radius error (group ``drum_radius``, off
by default: the transmission ratio sets the scale).
External rows measure O' (laser tracker) and optionally the orientation (camera) of some
poses; a homing reading is a pose measurement of the home pose (the controller assumes it).

Unknowns u = [theta (geometry, :class:`ParameterLayout`), c (m), X (N poses [p, eps])]. The
Jacobian is analytic: dl/da_0 = u_i (a frame anchor moves the pulley with it), dl/db' = -R^T u_i,
dl/dr = alpha - sin alpha (the exit point is stationary, Eq. 2.8), dl/dx = [J_p, J_omega H(eps)]
(Eq. 2.34, 2.1); the swivel tilts by central differences, all cables in one IK call.

Gauge. The lengths do not change under a rigid motion of the frame anchors that keeps the
swivel axes vertical (3 translations, the rotation about y) with the poses moved alike, nor
under a rigid change of the EE frame (6) with the poses re-expressed: 10 directions without
external data (the tilts about x and z too when the swivel tilts are free; the scale when the
drum radius is, but for the stretch of the drum-to-pulley span). Pose measurements remove some. The
null space of the weighted Jacobian is found by SVD, named by the rigid-motion generators
(:func:`gauge_generators`), and fixed explicitly: the geometry correction is kept orthogonal
(in the prior metric) to the null directions, i.e. the free-network, minimum-norm placement,
the most likely one under the survey priors. The solver works in that subspace.

Pure numpy/scipy, vectorised over poses and cables.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from .ik import InverseKinematicsError, inverse_kinematics
from .rotation import euler_rates_from_omega, h_matrix, rotation_matrix

GROUPS = ("frame_anchors", "ee_anchors", "pulley_radius", "swivel_tilt", "drum_radius", "cable_compliance")
DEFAULT_GROUPS = ("frame_anchors", "ee_anchors", "pulley_radius")
#: prior 1-sigma per group: the scale of the scaled coordinates and the metric of the gauge
#: (survey errors of the plant profiles and the population, docs/robustness.md)
PRIOR_SIGMA = {"frame_anchors": 1.5e-3, "ee_anchors": 0.3e-3, "pulley_radius": 1.0e-3,
               "swivel_tilt": 5.0e-3, "drum_radius": 1.0e-3, "cable_compliance": 0.05}
POSE_SCALE = (5.0e-3, 5.0e-3)        # m, rad: the scale of the pose unknowns
OFFSET_SCALE = 1.0e-2                # m: the scale of the encoder references
#: singular values below this fraction of the largest: unobservable (a gauge direction)
NULL_TOL = 1e-7
#: named directions whose weighted effect is below this fraction of the largest singular value
WEAK_TOL = 1e-4
TILT_STEP = 1e-6                     # rad, central differences of the swivel tilts
AXES = "xyz"


class CalibrationError(ValueError):
    """Bad calibration input or a fit that cannot be done (the message says why)."""


# ----------------------------------------------------------------------------------------
# parameters


@dataclass(frozen=True)
class ParameterLayout:
    """Which geometry parameters are unknown, and where they sit in the vector theta."""

    groups: tuple[str, ...]
    num_cables: int

    def __post_init__(self) -> None:
        bad = [g for g in self.groups if g not in GROUPS]
        if bad:
            raise CalibrationError(f"parameter group {bad[0]!r}: expected some of {', '.join(GROUPS)}")
        if len(set(self.groups)) != len(self.groups):
            raise CalibrationError(f"parameter groups repeated: {self.groups}")
        if not self.groups:
            raise CalibrationError("no parameter group to identify")

    def group_size(self, group: str) -> int:
        m = self.num_cables
        return {"frame_anchors": 3 * m, "ee_anchors": 3 * m, "pulley_radius": m, "swivel_tilt": 2 * m,
                "drum_radius": 1, "cable_compliance": 1}[group]

    @property
    def slices(self) -> dict[str, slice]:
        out, k = {}, 0
        for g in GROUPS:                 # fixed order, whatever order the groups were given in
            if g in self.groups:
                n = self.group_size(g)
                out[g] = slice(k, k + n)
                k += n
        return out

    @property
    def size(self) -> int:
        return sum(self.group_size(g) for g in self.groups)

    def names(self) -> list[str]:
        """One name per entry of theta (cables 1-based, as in Table 4.1)."""
        out: list[str] = []
        for g in self.slices:
            if g in ("frame_anchors", "ee_anchors"):
                out += [f"{g}[{i + 1}].{a}" for i in range(self.num_cables) for a in AXES]
            elif g == "pulley_radius":
                out += [f"pulley_radius[{i + 1}]" for i in range(self.num_cables)]
            elif g == "swivel_tilt":
                out += [f"swivel_tilt[{i + 1}].{a}" for i in range(self.num_cables) for a in ("t1", "t2")]
            else:
                out.append(g)
        return out

    def group_of(self) -> np.ndarray:
        """(P,) group name of each entry of theta."""
        out = np.empty(self.size, dtype=object)
        for g, s in self.slices.items():
            out[s] = g
        return out

    def prior_sigma(self) -> np.ndarray:
        """(P,) prior 1-sigma of each entry (the scaling of the scaled coordinates)."""
        out = np.empty(self.size)
        for g, s in self.slices.items():
            out[s] = PRIOR_SIGMA[g]
        return out

    def vector(self, geometry) -> np.ndarray:
        """theta of ``geometry``: anchors and radii absolute; swivel tilt and drum radius 0 (the base)."""
        parts = []
        for g in self.slices:
            if g == "frame_anchors":
                parts.append(np.asarray(geometry.frame_anchors_m, float).ravel())
            elif g == "ee_anchors":
                parts.append(np.asarray(geometry.ee_anchors_m, float).ravel())
            elif g == "pulley_radius":
                parts.append(np.asarray(geometry.pulley_radius_m, float).ravel())
            elif g == "swivel_tilt":
                parts.append(np.zeros(2 * self.num_cables))
            else:                        # drum_radius, cable_compliance: relative to the base
                parts.append(np.zeros(1))
        return np.concatenate(parts)


def tilt_basis(swivel_axis: np.ndarray) -> np.ndarray:
    """(m, 2, 3) two unit vectors normal to each base swivel axis (x-like, z-like for vertical axes)."""
    j = np.asarray(swivel_axis, float)
    helper = np.where(np.abs(j[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]]))
    e1 = helper - np.sum(helper * j, axis=1, keepdims=True) * j
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(j, e1)
    return np.stack([e1, e2], axis=1)


@dataclass(frozen=True)
class Model:
    """The base geometry (the robot description's) and the layout of what is identified."""

    base: object                 # corhda_kinematics.robot.Geometry
    layout: ParameterLayout

    @staticmethod
    def of(geometry, groups: tuple[str, ...] | list[str] = DEFAULT_GROUPS) -> Model:
        return Model(geometry, ParameterLayout(tuple(groups), int(geometry.frame_anchors_m.shape[0])))

    @property
    def m(self) -> int:
        return self.layout.num_cables

    def theta0(self) -> np.ndarray:
        return self.layout.vector(self.base)

    def geometry(self, theta: np.ndarray) -> object:
        """The base geometry with theta applied (a Geometry dataclass the IK takes)."""
        sl = self.layout.slices
        m = self.m
        ch = {}
        if "frame_anchors" in sl:
            ch["frame_anchors_m"] = np.asarray(theta[sl["frame_anchors"]], float).reshape(m, 3)
        if "ee_anchors" in sl:
            ch["ee_anchors_m"] = np.asarray(theta[sl["ee_anchors"]], float).reshape(m, 3)
        if "pulley_radius" in sl:
            ch["pulley_radius_m"] = np.asarray(theta[sl["pulley_radius"]], float).copy()
        if "swivel_tilt" in sl:
            ch["swivel_axis"] = self.swivel_axis(theta)
        return replace(self.base, **ch) if ch else self.base

    def swivel_axis(self, theta: np.ndarray) -> np.ndarray:
        """(m, 3) unit swivel axes j = (j_0 + t1 e1 + t2 e2) / |.|."""
        j0 = np.asarray(self.base.swivel_axis, float)
        if "swivel_tilt" not in self.layout.slices:
            return j0
        t = np.asarray(theta[self.layout.slices["swivel_tilt"]], float).reshape(self.m, 2)
        j = j0 + np.einsum("mk,mkd->md", t, tilt_basis(j0))
        return j / np.linalg.norm(j, axis=1, keepdims=True)

    def kappa(self, theta: np.ndarray) -> float:
        """Relative drum radius error (the true radius is (1 + kappa) r_D)."""
        sl = self.layout.slices
        return float(theta[sl["drum_radius"]][0]) if "drum_radius" in sl else 0.0

    def compliance(self, theta: np.ndarray) -> float:
        """Relative cable compliance change q: the cable's EA is EA_model / (1 + q)."""
        sl = self.layout.slices
        return float(theta[sl["cable_compliance"]][0]) if "cable_compliance" in sl else 0.0


# ----------------------------------------------------------------------------------------
# observations


@dataclass(frozen=True)
class PoseMeasurement:
    """An external measurement of pose ``index``: O' in the world frame (always) and, if given,
    the orientation (Euler angles of Eq. 2.1). ``kind`` names the instrument (tracker, camera, homing)."""

    index: int
    position_m: np.ndarray
    sigma_position_m: float
    euler_rad: np.ndarray | None = None
    sigma_rotation_rad: float = float("inf")
    kind: str = "external"


@dataclass(frozen=True)
class Observations:
    """N static poses: encoder readings as lengths (N, m), the stretch model's affine terms, the
    pose guesses (e.g. what the controller held) and the external pose measurements."""

    readings_m: np.ndarray               # (N, m) y = counts / xi
    pose_guess: np.ndarray               # (N, 6) initial poses
    scale: np.ndarray                    # (N, m) s of the unstretched-length model
    bias_m: np.ndarray                   # (N, m) b
    sigma_m: np.ndarray                  # (N, m) 1-sigma of a reading (noise and model)
    external: tuple[PoseMeasurement, ...] = ()
    stretch_scale: np.ndarray | None = None   # (N, m) d s / d q (group cable_compliance)
    stretch_bias_m: np.ndarray | None = None  # (N, m) d b / d q

    @staticmethod
    def make(readings_m, pose_guess, scale=None, bias_m=None, sigma_m: float | np.ndarray = 2e-5,
             external: tuple[PoseMeasurement, ...] | list[PoseMeasurement] = (), stretch_scale=None,
             stretch_bias_m=None) -> Observations:
        """Validated observations (shapes, finite values, sigmas > 0); one-line errors.

        ``stretch_scale`` / ``stretch_bias_m``: how s and b change per unit of the relative cable
        compliance q (EA -> EA / (1 + q)): the stretch term of the caller's model, for the
        cable_compliance group (default 0: no stretch)."""
        y = np.asarray(readings_m, dtype=float)
        if y.ndim != 2 or y.shape[0] < 1:
            raise CalibrationError(f"readings_m: expected (N, m) encoder lengths, got shape {y.shape}")
        n, m = y.shape
        x = np.asarray(pose_guess, dtype=float)
        if x.shape != (n, 6):
            raise CalibrationError(f"pose_guess: expected ({n}, 6) poses, got shape {x.shape}")
        s = np.ones((n, m)) if scale is None else np.broadcast_to(np.asarray(scale, float), (n, m)).copy()
        b = np.zeros((n, m)) if bias_m is None else np.broadcast_to(np.asarray(bias_m, float), (n, m)).copy()
        sig = np.broadcast_to(np.asarray(sigma_m, float), (n, m)).copy()
        ds = np.zeros((n, m)) if stretch_scale is None else np.broadcast_to(np.asarray(stretch_scale, float),
                                                                            (n, m)).copy()
        db = np.zeros((n, m)) if stretch_bias_m is None else np.broadcast_to(np.asarray(stretch_bias_m, float),
                                                                             (n, m)).copy()
        for name, a in (("readings_m", y), ("pose_guess", x), ("scale", s), ("bias_m", b), ("sigma_m", sig),
                        ("stretch_scale", ds), ("stretch_bias_m", db)):
            if not np.all(np.isfinite(a)):
                raise CalibrationError(f"{name}: contains non-finite values")
        if np.any(sig <= 0.0):
            raise CalibrationError("sigma_m: every reading needs a sigma > 0")
        if np.any(s <= 0.0):
            raise CalibrationError("scale: the unstretched-length scale must be > 0")
        ext = []
        for e in external:
            if not 0 <= int(e.index) < n:
                raise CalibrationError(f"external measurement of pose {e.index}: only {n} poses")
            pos = np.asarray(e.position_m, float)
            if pos.shape != (3,) or not np.all(np.isfinite(pos)):
                raise CalibrationError(f"external measurement of pose {e.index}: position must be 3 finite values")
            if not (e.sigma_position_m > 0.0):
                raise CalibrationError(f"external measurement of pose {e.index}: sigma_position_m must be > 0")
            eul = None if e.euler_rad is None else np.asarray(e.euler_rad, float)
            if eul is not None and (eul.shape != (3,) or not np.all(np.isfinite(eul)) or not e.sigma_rotation_rad > 0):
                raise CalibrationError(f"external measurement of pose {e.index}: orientation needs 3 finite angles "
                                       "and a sigma > 0")
            ext.append(replace(e, index=int(e.index), position_m=pos, euler_rad=eul))
        for a in (y, x, s, b, sig, ds, db):
            a.setflags(write=False)
        return Observations(y, x, s, b, sig, tuple(ext), ds, db)

    @property
    def num_poses(self) -> int:
        return int(self.readings_m.shape[0])

    @property
    def num_cables(self) -> int:
        return int(self.readings_m.shape[1])

    def subset(self, keep_external: tuple[str, ...]) -> Observations:
        """The same readings with only the external measurements of the kinds named."""
        return replace(self, external=tuple(e for e in self.external if e.kind in keep_external))


# ----------------------------------------------------------------------------------------
# the model and its Jacobian


@dataclass(frozen=True)
class Unknowns:
    """u = [theta, c, X] split."""

    theta: np.ndarray
    offsets_m: np.ndarray
    poses: np.ndarray

    def vector(self) -> np.ndarray:
        return np.concatenate([self.theta, self.offsets_m, self.poses.ravel()])

    @staticmethod
    def split(u: np.ndarray, p: int, m: int) -> Unknowns:
        return Unknowns(u[:p], u[p:p + m], u[p + m:].reshape(-1, 6))


def unknown_scale(model: Model, n: int) -> np.ndarray:
    """(U,) the scale of every unknown (prior sigmas; poses and references by POSE_SCALE, OFFSET_SCALE)."""
    pose = np.tile(np.repeat(np.asarray(POSE_SCALE), 3), n)
    return np.concatenate([model.layout.prior_sigma(), np.full(model.m, OFFSET_SCALE), pose])


def _affine(model: Model, theta: np.ndarray, obs: Observations) -> tuple[np.ndarray, np.ndarray]:
    """(s, b) of the unstretched-length model with the compliance change q applied."""
    q = model.compliance(theta)
    if q == 0.0 or obs.stretch_scale is None:
        return obs.scale, obs.bias_m
    return obs.scale + q * obs.stretch_scale, obs.bias_m + q * obs.stretch_bias_m


def predict(model: Model, u: Unknowns, obs: Observations):
    """Model readings (N, m) and the IK at the poses (strict: raises for an unreachable pose)."""
    geo = model.geometry(u.theta)
    ik = inverse_kinematics(geo, u.poses)
    k = model.kappa(u.theta)
    s, b = _affine(model, u.theta, obs)
    return (s * ik.lengths_m + b + u.offsets_m[None, :]) / (1.0 + k), ik


def residuals(model: Model, u: Unknowns, obs: Observations) -> np.ndarray:
    """Weighted residuals: readings (N m, pose-major), then per external measurement 3 (+ 3)."""
    y, _ = predict(model, u, obs)
    parts = [((y - obs.readings_m) / obs.sigma_m).ravel()]
    for e in obs.external:
        parts.append((u.poses[e.index, :3] - e.position_m) / e.sigma_position_m)
        if e.euler_rad is not None:
            parts.append((u.poses[e.index, 3:] - e.euler_rad) / e.sigma_rotation_rad)
    return np.concatenate(parts)


def _tilt_columns(model: Model, theta: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, m, 2) dl_i / dt_(i,k) by central differences; every cable's tilt k perturbed at once
    (a cable's length depends on its own axis only), so 4 IK calls for all cables."""
    sl = model.layout.slices["swivel_tilt"]
    out = np.empty((poses.shape[0], model.m, 2))
    for k in range(2):
        d = np.zeros_like(theta)
        d[sl] = np.tile(np.eye(2)[k], model.m) * TILT_STEP
        lp = inverse_kinematics(model.geometry(theta + d), poses).lengths_m
        lm = inverse_kinematics(model.geometry(theta - d), poses).lengths_m
        out[:, :, k] = (lp - lm) / (2.0 * TILT_STEP)
    return out


def jacobian(model: Model, u: Unknowns, obs: Observations) -> np.ndarray:
    """d residuals / d u (dense, rows as :func:`residuals`, columns [theta, c, X])."""
    lay = model.layout
    p_size, m, n = lay.size, model.m, obs.num_poses
    y, ik = predict(model, u, obs)
    k = model.kappa(u.theta)
    s_eff, _ = _affine(model, u.theta, obs)
    w = s_eff / (1.0 + k) / obs.sigma_m                  # (N, m) d y / d l, weighted
    rows = n * m + sum(3 + (3 if e.euler_rad is not None else 0) for e in obs.external)
    jac = np.zeros((rows, p_size + m + 6 * n))
    r_idx = (np.arange(n)[:, None] * m + np.arange(m)[None, :])          # (N, m) row of (n, i)
    cable = np.broadcast_to(np.arange(m)[None, :], (n, m))
    sl = lay.slices
    unit = ik.unit                                                     # (N, m, 3)
    if "frame_anchors" in sl:
        cols = sl["frame_anchors"].start + 3 * cable[..., None] + np.arange(3)
        jac[r_idx[..., None], cols] = w[..., None] * unit                # dl/da_0 = u
    if "ee_anchors" in sl:
        rt_u = np.einsum("nji,nmj->nmi", ik.rotation, unit)            # R^T u
        cols = sl["ee_anchors"].start + 3 * cable[..., None] + np.arange(3)
        jac[r_idx[..., None], cols] = -w[..., None] * rt_u              # dl/db' = -R^T u
    if "pulley_radius" in sl:
        alpha = ik.wrap_rad
        jac[r_idx, sl["pulley_radius"].start + cable] = w * (alpha - np.sin(alpha))
    if "swivel_tilt" in sl:
        cols = sl["swivel_tilt"].start + 2 * cable[..., None] + np.arange(2)
        jac[r_idx[..., None], cols] = w[..., None] * _tilt_columns(model, u.theta, u.poses)
    if "drum_radius" in sl:
        jac[r_idx, sl["drum_radius"].start] = -(y / (1.0 + k)) / obs.sigma_m
    if "cable_compliance" in sl and obs.stretch_scale is not None:
        jac[r_idx, sl["cable_compliance"].start] = ((obs.stretch_scale * ik.lengths_m + obs.stretch_bias_m)
                                                    / (1.0 + k) / obs.sigma_m)
    jac[r_idx, p_size + cable] = 1.0 / (1.0 + k) / obs.sigma_m          # encoder references
    jp = ik.jacobian[:, :, :3]
    jo = np.einsum("nmk,nkj->nmj", ik.jacobian[:, :, 3:], h_matrix(u.poses[:, 3:]))   # omega = H eps_dot
    cols = p_size + m + 6 * np.arange(n)[:, None, None] + np.arange(6)[None, None, :]
    jac[r_idx[..., None], np.broadcast_to(cols, (n, m, 6))] = w[..., None] * np.concatenate([jp, jo], axis=-1)
    r = n * m
    for e in obs.external:
        c0 = p_size + m + 6 * e.index
        jac[r + np.arange(3), c0 + np.arange(3)] = 1.0 / e.sigma_position_m
        r += 3
        if e.euler_rad is not None:
            jac[r + np.arange(3), c0 + 3 + np.arange(3)] = 1.0 / e.sigma_rotation_rad
            r += 3
    return jac


def numerical_jacobian(model: Model, u: Unknowns, obs: Observations, step: float = 1e-7) -> np.ndarray:
    """Central differences of :func:`residuals` (the check of :func:`jacobian`)."""
    p, m = model.layout.size, model.m
    x = u.vector()
    cols = []
    for j in range(x.size):
        d = np.zeros_like(x)
        d[j] = step
        rp = residuals(model, Unknowns.split(x + d, p, m), obs)
        rm = residuals(model, Unknowns.split(x - d, p, m), obs)
        cols.append((rp - rm) / (2.0 * step))
    return np.stack(cols, axis=1)


# ----------------------------------------------------------------------------------------
# gauge: the named rigid-motion generators and the null space


def gauge_generators(model: Model, u: Unknowns, obs: Observations) -> tuple[list[str], np.ndarray]:
    """Named directions in u that leave the encoder readings unchanged (to first order) when no
    pose is measured: (names, G (U, g)) in physical units (1 m, 1 rad, 1 relative scale).

    frame_translation_*: anchors and poses translated; frame_rotation_*: anchors (and swivel
    axes, if tilted) and poses rotated about the anchors' centroid (x and z tilt the swivel
    axes, so without the swivel_tilt group only the rotation about y leaves the lengths alone);
    ee_translation_* / ee_rotation_*: the EE frame moved within the body, the poses re-expressed;
    scale (drum_radius group only): every length and the transmission ratio together."""
    lay = model.layout
    sl = lay.slices
    m, n = model.m, u.poses.shape[0]
    p_size = lay.size
    size = p_size + m + 6 * n
    names: list[str] = []
    cols: list[np.ndarray] = []
    frame = model.geometry(u.theta).frame_anchors_m
    ee = model.geometry(u.theta).ee_anchors_m
    centre = frame.mean(axis=0)
    pos, eps = u.poses[:, :3], u.poses[:, 3:]
    rot = rotation_matrix(eps)
    eye = np.eye(3)

    def vec() -> np.ndarray:
        return np.zeros(size)

    def put_poses(g: np.ndarray, dp: np.ndarray, deps: np.ndarray) -> None:
        g[p_size + m:] = np.concatenate([dp, deps], axis=1).ravel()

    for k in range(3):                                   # frame translation
        g = vec()
        if "frame_anchors" in sl:
            g[sl["frame_anchors"]] = np.tile(eye[k], m)
        put_poses(g, np.broadcast_to(eye[k], (n, 3)), np.zeros((n, 3)))
        names.append(f"frame_translation_{AXES[k]}")
        cols.append(g)
    for k in range(3):                                   # frame rotation about the centroid
        g = vec()
        w = eye[k]
        if "frame_anchors" in sl:
            g[sl["frame_anchors"]] = np.cross(w, frame - centre).ravel()
        if "swivel_tilt" in sl:
            j = model.swivel_axis(u.theta)
            basis = tilt_basis(np.asarray(model.base.swivel_axis, float))
            t = u.theta[sl["swivel_tilt"]].reshape(m, 2)
            raw = np.asarray(model.base.swivel_axis, float) + np.einsum("mk,mkd->md", t, basis)
            norm = np.linalg.norm(raw, axis=1)
            # dj/dt_k = (I - j j^T) e_k / |raw|: solve dj/dt dt = w x j (2 unknowns per cable)
            djdt = (basis - np.einsum("md,mkd->mk", j, basis)[..., None] * j[:, None, :]) / norm[:, None, None]
            target = np.cross(w, j)
            # least squares per cable, batched: (A A^T) dt = A target with A = djdt (2 x 3)
            dt = np.linalg.solve(np.einsum("mkd,mld->mkl", djdt, djdt),
                                 np.einsum("mkd,md->mk", djdt, target)[..., None])[..., 0]
            g[sl["swivel_tilt"]] = dt.ravel()
        put_poses(g, np.cross(w, pos - centre), euler_rates_from_omega(eps, np.broadcast_to(w, (n, 3))))
        names.append(f"frame_rotation_{AXES[k]}")
        cols.append(g)
    for k in range(3):                                   # EE frame translation
        g = vec()
        if "ee_anchors" in sl:
            g[sl["ee_anchors"]] = np.tile(eye[k], m)
        put_poses(g, -rot[:, :, k], np.zeros((n, 3)))
        names.append(f"ee_translation_{AXES[k]}")
        cols.append(g)
    for k in range(3):                                   # EE frame rotation about O'
        g = vec()
        if "ee_anchors" in sl:
            g[sl["ee_anchors"]] = np.cross(eye[k], ee).ravel()
        put_poses(g, np.zeros((n, 3)), euler_rates_from_omega(eps, -rot[:, :, k]))
        names.append(f"ee_rotation_{AXES[k]}")
        cols.append(g)
    if "drum_radius" in sl:                              # scale: lengths and drum radius together
        g = vec()
        if "frame_anchors" in sl:
            g[sl["frame_anchors"]] = frame.ravel()
        if "ee_anchors" in sl:
            g[sl["ee_anchors"]] = ee.ravel()
        if "pulley_radius" in sl:
            g[sl["pulley_radius"]] = model.geometry(u.theta).pulley_radius_m
        g[sl["drum_radius"]] = 1.0 + model.kappa(u.theta)
        g[p_size:p_size + m] = u.offsets_m + obs.bias_m.mean(axis=0)
        put_poses(g, pos, np.zeros((n, 3)))
        names.append("scale")
        cols.append(g)
    return names, np.stack(cols, axis=1)


@dataclass(frozen=True)
class Direction:
    """An unobservable (or weakly observable) direction: named generators and their weights
    (largest 1), or the parameters it moves most when no generator explains it."""

    terms: tuple[tuple[str, float], ...]
    singular_value: float              # relative to the largest singular value
    named: bool

    def label(self) -> str:
        def term(n: str, c: float) -> str:
            t = f"{c:.2g}"
            return n if t == "1" else f"-{n}" if t == "-1" else f"{t} {n}"

        return " + ".join(term(n, c) for n, c in self.terms)


@dataclass(frozen=True)
class Observability:
    """SVD of the identification Jacobian (weighted, prior-scaled, the poses eliminated) and what it says.

    ``singular_values``: of the reduced Jacobian of [theta, c] (sqrt of the eigenvalues of the
    Schur complement of the poses), relative to the largest; ``null_directions``: the exact
    gauge, named by the generators where they explain it; ``weak_directions``: named generators
    that are observable but barely (relative singular value below WEAK_TOL);
    ``condition_number``: of the reduced Jacobian with the gauge fixed; ``posterior_sigma`` (P,)
    1-sigma of theta with the gauge fixed and the poses and references estimated alongside
    (the readings' sigmas as given); ``gauge_basis`` (P + m, k) the null space (scaled)."""

    singular_values: np.ndarray
    null_directions: tuple[Direction, ...]
    weak_directions: tuple[Direction, ...]
    condition_number: float
    posterior_sigma: np.ndarray
    offsets_sigma_m: np.ndarray
    gauge_basis: np.ndarray
    weakest: Direction
    parameter_names: tuple[str, ...]
    groups: np.ndarray

    @property
    def null_dimension(self) -> int:
        return int(self.gauge_basis.shape[1])

    def group_summary(self, layout: ParameterLayout) -> dict[str, dict[str, float]]:
        """Per group: prior sigma, rms and largest posterior sigma (same units as theta)."""
        out = {}
        for g, s in layout.slices.items():
            ps = self.posterior_sigma[s]
            out[g] = {"prior": PRIOR_SIGMA[g], "rms": float(np.sqrt(np.mean(ps * ps))), "max": float(ps.max())}
        return out


def reduced_information(model: Model, u: Unknowns, obs: Observations) -> np.ndarray:
    """(D, D), D = P + m: the information about [theta, c] (prior-scaled) with every pose estimated
    alongside: sum over poses of the Schur complement J_t^T J_t - J_t^T J_x (J_x^T J_x)^-1 J_x^T J_t
    (the poses' own external measurements included in J_x^T J_x), vectorised over poses."""
    n = obs.num_poses
    d = model.layout.size + model.m
    jac = jacobian(model, u, obs) * unknown_scale(model, n)[None, :]
    jt = jac[:, :d]
    jx = jac[:, d:].reshape(jac.shape[0], n, 6)
    xx = np.einsum("rni,rnj->nij", jx, jx)                              # (N, 6, 6)
    xt = np.einsum("rni,rd->nid", jx, jt)                               # (N, 6, D)
    return jt.T @ jt - np.einsum("nid,nie->de", xt, np.linalg.solve(xx, xt))


def _rref(rows: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Reduced row echelon form of a (k, g) matrix of full row rank (partial pivoting, left to right)."""
    a = rows.astype(float).copy()
    r = 0
    for c in range(a.shape[1]):
        if r == a.shape[0]:
            break
        p = r + int(np.argmax(np.abs(a[r:, c])))
        if abs(a[p, c]) < tol:
            continue
        a[[r, p]] = a[[p, r]]
        a[r] /= a[r, c]
        others = np.arange(a.shape[0]) != r
        a[others] -= np.outer(a[others, c], a[r])
        r += 1
    return a[:r]


def _generator_directions(info: np.ndarray, gens: np.ndarray, names: list[str], lam_max: float, lo: float,
                          hi: float) -> list[Direction]:
    """The combinations of named generators (columns of ``gens``, physical units, [theta, c] part
    scaled) whose relative singular value lies in [lo, hi): the eigenvectors of their Gram in
    ``info``, as the sparsest readable basis: the reduced row echelon form in the generators'
    physical coefficients (one pivot generator each, frame generators first), terms below 5 % of
    the largest (in the prior-scaled metric) dropped."""
    norms = np.linalg.norm(gens, axis=0)
    gn = gens / norms
    lam, vec = np.linalg.eigh(gn.T @ info @ gn)
    rel = np.sqrt(np.maximum(lam, 0.0) / lam_max)
    sub = vec[:, (rel >= lo) & (rel < hi)]                              # (g, k), normalised generators
    if sub.size == 0:
        return []
    out = []
    for row in _rref((sub / norms[:, None]).T):                         # (k, g) physical coefficients
        weight = np.abs(row * norms)                                    # each term's share, normalised units
        row = np.where(weight < 0.05 * weight.max(), 0.0, row)
        v = gn @ (row * norms)
        sv = float(np.sqrt(max(v @ info @ v, 0.0) / lam_max) / np.linalg.norm(v))
        nz = np.flatnonzero(row)
        out.append(Direction(tuple((names[j], float(row[j] / row[nz[0]])) for j in nz), sv, True))
    return out


def restricted_basis(gauge: np.ndarray, p_size: int) -> np.ndarray:
    """(P, P - k) orthonormal basis of the geometry corrections orthogonal (prior metric) to the
    geometry part of the ``gauge`` directions ((P + m, k), scaled): the minimum-norm placement."""
    k = gauge.shape[1]
    if k == 0:
        return np.eye(p_size)
    _, s, vt = np.linalg.svd(gauge[:p_size].T, full_matrices=True)
    if np.sum(s > 1e-9) < k:
        raise CalibrationError("a gauge direction moves no geometry parameter: the encoder references "
                               "themselves are unobservable (too few poses)")
    return vt[k:].T


def _weakest(vec: np.ndarray, names: list[str]) -> Direction:
    """A direction by the (at most 4) parameters it moves most, those above 5 % of the largest, scaled so
    that the largest is +1 (an eigenvector's sign is arbitrary: it differs between BLAS runs)."""
    top = np.argsort(-np.abs(vec), kind="stable")[:4]
    big = float(vec[top[0]])
    return Direction(tuple((names[j], float(vec[j] / big)) for j in top if abs(vec[j]) >= 0.05 * abs(big)), 0.0, False)


def observability(model: Model, u: Unknowns, obs: Observations, null_tol: float = NULL_TOL,
                  weak_tol: float = WEAK_TOL, prior_weight: float = 0.0) -> Observability:
    """SVD of the identification Jacobian at ``u`` (poses eliminated): the null space (gauge)
    named, the weakly observable combinations of named generators, the condition number (of the
    data, gauge fixed) and the posterior sigmas with the gauge fixed (with the survey priors of
    weight ``prior_weight``, as :func:`calibrate` uses them; 0: the data alone)."""
    lay = model.layout
    p_size, m, n = lay.size, model.m, obs.num_poses
    if n * m + 3 * len(obs.external) < p_size + m + 6 * n:
        raise CalibrationError(f"{n * m} readings for {p_size + m + 6 * n} unknowns: add poses "
                               f"(each pose adds {m} readings and 6 unknowns)")
    info = reduced_information(model, u, obs)
    lam, vec = np.linalg.eigh(info)
    lam = np.maximum(lam[::-1], 0.0)
    vec = vec[:, ::-1]
    lam_max = float(lam[0])
    null_mask = lam < (null_tol * null_tol) * lam_max
    gauge = vec[:, null_mask]                            # (D, k) scaled [theta, c]
    scale = unknown_scale(model, n)[:p_size + m]
    names, g_full = gauge_generators(model, u, obs)
    gens = g_full[:p_size + m] / scale[:, None]
    dirs = _generator_directions(info, gens, names, lam_max, 0.0, null_tol)
    pnames = lay.names() + [f"encoder_reference[{i + 1}]" for i in range(m)]
    if gauge.shape[1] > len(dirs):                       # null directions no generator explains
        q, _ = np.linalg.qr(gens)
        rest = gauge - q @ (q.T @ gauge)
        u_r, s_r, _ = np.linalg.svd(rest, full_matrices=False)
        for v in u_r[:, s_r > 1e-6].T[: gauge.shape[1] - len(dirs)]:
            dirs.append(_weakest(v, pnames))
    weak = _generator_directions(info, gens, names, lam_max, null_tol, weak_tol)
    z = restricted_basis(gauge, p_size)
    basis = np.zeros((p_size + m, z.shape[1] + m))
    basis[:p_size, :z.shape[1]] = z
    basis[p_size:, z.shape[1]:] = np.eye(m)
    red = basis.T @ info @ basis
    lr, vr = np.linalg.eigh(red)
    cond = float(np.sqrt(lr[-1] / lr[0])) if lr[0] > 0 else float("inf")
    prior = np.zeros(red.shape[0])
    prior[:z.shape[1]] = float(prior_weight) ** 2                     # the priors in scaled coordinates: I
    cov = basis @ np.linalg.solve(red + np.diag(prior), basis.T)
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scale
    weakest = _weakest(basis @ vr[:, 0], pnames)
    weakest = replace(weakest, singular_value=float(np.sqrt(max(lr[0], 0.0) / lam_max)))
    return Observability(np.sqrt(lam / lam_max), tuple(dirs), tuple(weak), cond, sig[:p_size], sig[p_size:],
                         gauge, weakest, tuple(lay.names()), lay.group_of())


# ----------------------------------------------------------------------------------------
# the fit


@dataclass(frozen=True)
class Calibration:
    """The identified geometry with the poses and encoder references estimated alongside."""

    model: Model
    theta: np.ndarray
    offsets_m: np.ndarray
    poses: np.ndarray
    residual_rms_m: float               # rms of the encoder residuals
    residual_max_m: float
    external_rms_m: float               # rms of the position residuals of the external measurements (nan: none)
    cost: float
    iterations: int
    observability: Observability
    message: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def geometry(self):
        return self.model.geometry(self.theta)

    @property
    def kappa(self) -> float:
        return self.model.kappa(self.theta)


def initial_offsets(model: Model, theta: np.ndarray, obs: Observations) -> np.ndarray:
    """Encoder references that fit the pose guesses best (the median per cable)."""
    try:
        ik = inverse_kinematics(model.geometry(theta), obs.pose_guess)
    except InverseKinematicsError as exc:
        raise CalibrationError(f"pose_guess: {exc}") from None
    k = model.kappa(theta)
    s, b = _affine(model, theta, obs)
    return np.median(obs.readings_m * (1.0 + k) - s * ik.lengths_m - b, axis=0)


def calibrate(model: Model, obs: Observations, theta0: np.ndarray | None = None, max_iterations: int = 100,
              null_tol: float = NULL_TOL, prior_weight: float = 0.0) -> Calibration:
    """Bundle adjustment (scipy least_squares, Levenberg-Marquardt, analytic Jacobian) of the
    geometry, the encoder references and the poses; the gauge found at the start is fixed to the
    minimum-norm placement relative to ``theta0`` (default: the base geometry).

    ``prior_weight`` > 0 adds the survey priors (PRIOR_SIGMA / prior_weight) on the geometry
    outside the gauge: the weakly observable directions then stay near ``theta0`` instead of
    following the noise (a MAP estimate; 0: the data alone)."""
    if not (np.isfinite(prior_weight) and prior_weight >= 0.0):
        raise CalibrationError(f"prior_weight: {prior_weight} must be a finite value >= 0")
    if obs.num_cables != model.m:
        raise CalibrationError(f"readings for {obs.num_cables} cables, the robot has {model.m}")
    lay = model.layout
    p_size, m, n = lay.size, model.m, obs.num_poses
    th0 = model.theta0() if theta0 is None else np.asarray(theta0, float)
    if th0.shape != (p_size,):
        raise CalibrationError(f"theta0: expected {p_size} values, got shape {th0.shape}")
    u0 = Unknowns(th0, initial_offsets(model, th0, obs), obs.pose_guess.copy())
    obs0 = observability(model, u0, obs, null_tol=null_tol)
    scale = unknown_scale(model, n)
    z = restricted_basis(obs0.gauge_basis, p_size)      # theta = theta0 + S_theta Z w
    zs = scale[:p_size, None] * z
    x0 = u0.vector()
    k_w = z.shape[1]

    def unpack(v: np.ndarray) -> Unknowns:
        return Unknowns.split(x0 + np.concatenate([zs @ v[:k_w], scale[p_size:] * v[k_w:]]), p_size, m)

    rows = n * m + sum(3 + (3 if e.euler_rad is not None else 0) for e in obs.external)
    pw = float(prior_weight)
    # the prior rows: ||S^-1 (theta - theta0)|| = ||Z w|| = ||w|| (Z orthonormal)
    prior_rows = k_w if pw > 0.0 else 0

    def fun(v: np.ndarray) -> np.ndarray:
        try:
            r = residuals(model, unpack(v), obs)
        except InverseKinematicsError:
            r = np.full(rows, 1e6)                    # push the solver away from unreachable poses
        return np.concatenate([r, pw * v[:prior_rows]]) if prior_rows else r

    def jac(v: np.ndarray) -> np.ndarray:
        try:
            j = jacobian(model, unpack(v), obs)
            j = np.concatenate([j[:, :p_size] @ zs, j[:, p_size:] * scale[None, p_size:]], axis=1)
        except InverseKinematicsError:
            j = np.zeros((rows, v.size))
        if prior_rows:
            j = np.vstack([j, np.hstack([pw * np.eye(k_w), np.zeros((k_w, v.size - k_w))])])
        return j

    n_v = k_w + m + 6 * n
    sol = least_squares(fun, np.zeros(n_v), jac=jac, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14,
                        max_nfev=max_iterations * (n_v + 1))
    u = unpack(sol.x)
    try:
        y, _ = predict(model, u, obs)
    except InverseKinematicsError as exc:
        raise CalibrationError(f"the fit left the workspace: {exc}") from None
    res = y - obs.readings_m
    ext = [u.poses[e.index, :3] - e.position_m for e in obs.external]
    ext_rms = float(np.sqrt(np.mean(np.square(ext)))) if ext else float("nan")
    final = observability(model, u, obs, null_tol=null_tol, prior_weight=pw)
    return Calibration(model, u.theta, u.offsets_m, u.poses, float(np.sqrt(np.mean(res * res))),
                       float(np.abs(res).max()), ext_rms, float(sol.cost), int(sol.nfev), final, str(sol.message),
                       {"prior_weight": pw})


# ----------------------------------------------------------------------------------------
# pose selection


def pose_information(model: Model, poses: np.ndarray, sigma_m: float) -> np.ndarray:
    """(N, 2, P + m) what each pose adds about [theta, c] once its own 6 DOF are estimated: the
    readings projected on the left null space of the pose Jacobian (m - 6 = 2 redundant lengths),
    scaled by the priors. The information of a set of poses is sum Q_n^T Q_n."""
    lay = model.layout
    n = poses.shape[0]
    m = model.m
    obs = Observations.make(np.zeros((n, m)), poses, sigma_m=sigma_m)
    u = Unknowns(model.theta0(), np.zeros(m), np.asarray(poses, float))
    jac = jacobian(model, u, obs)
    scale = unknown_scale(model, n)
    js = jac * scale[None, :]
    p_size = lay.size
    jt = js[:, :p_size + m].reshape(n, m, p_size + m)
    k = np.arange(n)
    jx = js[:, p_size + m:].reshape(n, m, n, 6)[k, :, k, :]                # (N, m, 6) each pose's own block
    uu, _, _ = np.linalg.svd(jx, full_matrices=True)                 # (N, m, m)
    left_null = uu[:, :, 6:]                                          # (N, m, m - 6)
    return np.einsum("nmk,nmp->nkp", left_null, jt)


def select_poses(model: Model, candidates: np.ndarray, count: int, sigma_m: float = 2e-5,
                 first: tuple[int, ...] = ()) -> np.ndarray:
    """Greedy D-optimal choice of ``count`` candidate poses (indices): each step adds the pose
    that most increases log det of the information of [theta, c] (prior-scaled, with the unit
    prior as the start, so the gauge directions weigh alike for every candidate). ``first``:
    indices taken before the greedy steps."""
    cand = np.asarray(candidates, float)
    if cand.ndim != 2 or cand.shape[1] != 6 or cand.shape[0] < 1:
        raise CalibrationError(f"candidates: expected (C, 6) poses, got shape {cand.shape}")
    if not 1 <= int(count) <= cand.shape[0]:
        raise CalibrationError(f"count: {count} poses from {cand.shape[0]} candidates")
    q = pose_information(model, cand, sigma_m)                        # (C, 2, D)
    d = q.shape[2]
    info = np.eye(d)
    chosen: list[int] = []
    for j in first:
        chosen.append(int(j))
        info += q[j].T @ q[j]
    avail = np.ones(cand.shape[0], bool)
    avail[chosen] = False
    while len(chosen) < int(count):
        inv = np.linalg.inv(info)
        t = np.einsum("ckd,de,cle->ckl", q, inv, q)                   # Q M^-1 Q^T per candidate
        gain = np.linalg.slogdet(np.eye(t.shape[1])[None] + t)[1]
        gain[~avail] = -np.inf
        j = int(np.argmax(gain))
        chosen.append(j)
        avail[j] = False
        info += q[j].T @ q[j]
    return np.asarray(chosen, dtype=int)
