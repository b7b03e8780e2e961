"""Geometry self-calibration (corhda_kinematics.calibration): the analytic Jacobian against finite
differences, recovery of a known perturbed geometry from noise-free readings, the named gauge
directions of the observability analysis, and one-line errors for bad input."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_kinematics import calibration as cal
from corhda_kinematics.robot import load_robot

ROBOT = load_robot("corhda")
HOME = np.asarray(ROBOT.home_pose, float)


def _poses(n: int, seed: int = 0) -> np.ndarray:
    """Poses inside the workspace (between the pulley layers, tilted up to 0.2 rad)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.35, 0.85, n), rng.uniform(1.0, 1.25, n), rng.uniform(0.5, 1.3, n),
                            rng.uniform(-0.2, 0.2, (n, 3))])


def _stretch(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    """A stretch model like the controller's: s = 1 - f / EA, b = span s, d/dq = the stretch itself."""
    f = np.random.default_rng(seed).uniform(30.0, 150.0, (n, 8))
    s = 1.0 - f / 1e5
    span = ROBOT.geometry.drum_to_pulley_length_m
    return {"scale": s, "bias_m": span * s, "stretch_scale": -f / 1e5, "stretch_bias_m": -span * f / 1e5}


def _perturbed(model: cal.Model, gauge: np.ndarray, seed: int = 2) -> np.ndarray:
    """theta0 + a survey-sized perturbation inside the gauge slice (orthogonal to the gauge's geometry part)."""
    rng = np.random.default_rng(seed)
    lay = model.layout
    z = cal.restricted_basis(gauge, lay.size)
    return model.theta0() + lay.prior_sigma() * (z @ (z.T @ rng.normal(0.0, 1.0, lay.size)))


def test_the_analytic_jacobian_matches_finite_differences():
    n = 10
    model = cal.Model.of(ROBOT.geometry, cal.GROUPS)            # every group, the swivel tilts too
    rng = np.random.default_rng(3)
    theta = model.theta0() + model.layout.prior_sigma() * rng.normal(0.0, 0.5, model.layout.size)
    poses = _poses(n)
    ext = [cal.PoseMeasurement(0, poses[0, :3], 5e-5, kind="tracker"),
           cal.PoseMeasurement(3, poses[3, :3], 5e-4, poses[3, 3:], 5e-3, "camera")]
    obs = cal.Observations.make(np.zeros((n, 8)), poses, sigma_m=3e-6, external=ext, **_stretch(n))
    u = cal.Unknowns(theta, rng.normal(0.0, 0.01, 8), poses)
    jac = cal.jacobian(model, u, obs)
    num = cal.numerical_jacobian(model, u, obs, step=1e-7)
    scale = np.abs(jac).max(axis=0) + 1.0
    assert np.max(np.abs(jac - num) / scale) < 1e-5, np.unravel_index(np.argmax(np.abs(jac - num) / scale), jac.shape)


@pytest.mark.slow  # ~2 s per case
@pytest.mark.parametrize("with_homing", [False, True])
def test_a_known_perturbed_geometry_is_recovered_from_noise_free_readings(with_homing):
    n = 45
    model = cal.Model.of(ROBOT.geometry, cal.DEFAULT_GROUPS + ("cable_compliance",))
    truth_poses = _poses(n)
    if with_homing:
        truth_poses[0] = HOME
    rng = np.random.default_rng(4)
    guess = truth_poses + rng.normal(0.0, 2e-3, truth_poses.shape)
    ext = [cal.PoseMeasurement(0, HOME[:3], 1e-5, HOME[3:], 1e-5, "homing")] if with_homing else []
    if with_homing:
        guess[0] = HOME
    st = _stretch(n)
    probe = cal.Observations.make(np.zeros((n, 8)), guess, sigma_m=3e-6, external=ext, **st)
    u0 = cal.Unknowns(model.theta0(), np.zeros(8), guess)
    gauge = cal.observability(model, u0, probe).gauge_basis       # the slice the solver will use
    theta = _perturbed(model, gauge)
    theta[model.layout.slices["cable_compliance"]] = 0.03          # EA 3 % softer than the model
    offsets = rng.normal(0.0, 0.01, 8)
    y, _ = cal.predict(model, cal.Unknowns(theta, offsets, truth_poses), probe)
    obs = cal.Observations.make(y, guess, sigma_m=3e-6, external=ext, **st)
    res = cal.calibrate(model, obs)
    assert res.residual_rms_m < 1e-9
    assert np.max(np.abs(res.theta - theta)) < 1e-6               # metres (anchors, radii), relative (EA)
    assert np.max(np.abs(res.poses[:, :3] - truth_poses[:, :3])) < 1e-6
    assert np.max(np.abs(res.offsets_m - offsets)) < 1e-6
    assert np.max(np.abs(theta - model.theta0())) > 1e-3          # the perturbation was not trivial


def _null_labels(groups, ext=(), n: int = 50, stretch: bool = True) -> list[str]:
    poses = _poses(n)
    poses[0] = HOME
    model = cal.Model.of(ROBOT.geometry, groups)
    obs = cal.Observations.make(np.zeros((n, 8)), poses, sigma_m=3e-6, external=list(ext),
                                **(_stretch(n) if stretch else {}))
    ob = cal.observability(model, cal.Unknowns(model.theta0(), np.zeros(8), poses), obs)
    assert ob.null_dimension == len(ob.null_directions)           # every null direction is in the list
    return [d.label() for d in ob.null_directions]


def test_observability_names_the_gauge_directions():
    # encoders only: the frame's placement (3 translations, the rotation about the vertical swivel axes)
    # and the EE frame within the body (6)
    assert _null_labels(cal.DEFAULT_GROUPS) == [
        "frame_translation_x", "frame_translation_y", "frame_translation_z", "frame_rotation_y",
        "ee_translation_x", "ee_translation_y", "ee_translation_z", "ee_rotation_x", "ee_rotation_y", "ee_rotation_z"]
    # the homing pose known: only the frame and the EE frame moved together remain
    homing = [cal.PoseMeasurement(0, HOME[:3], 1e-5, HOME[3:], 1e-5, "homing")]
    assert _null_labels(cal.DEFAULT_GROUPS, homing) == [
        "frame_translation_x + ee_translation_x", "frame_translation_y + ee_translation_y",
        "frame_translation_z + ee_translation_z", "frame_rotation_y + ee_rotation_y"]
    # with the swivel tilts free the frame may also tilt; with the drum radius free the scale is lost but
    # for the stretch of the drum-to-pulley span (weakly observable), and lost entirely without stretch
    labels = _null_labels(cal.GROUPS)
    assert {"frame_rotation_x", "frame_rotation_z"} <= set(labels) and len(labels) == 12
    assert _weak_labels(cal.GROUPS) == ["scale"]
    assert "scale" in _null_labels(cal.GROUPS, stretch=False)


def _weak_labels(groups, n: int = 50) -> list[str]:
    poses = _poses(n)
    model = cal.Model.of(ROBOT.geometry, groups)
    obs = cal.Observations.make(np.zeros((n, 8)), poses, sigma_m=3e-6, **_stretch(n))
    return [d.label() for d in cal.observability(model, cal.Unknowns(model.theta0(), np.zeros(8), poses),
                                                 obs).weak_directions]


def test_pose_selection_beats_random_poses():
    cand = _poses(400, seed=7)
    model = cal.Model.of(ROBOT.geometry)
    idx = cal.select_poses(model, cand, 40, sigma_m=3e-6)
    assert len(set(idx.tolist())) == 40

    def cond(p: np.ndarray) -> float:
        obs = cal.Observations.make(np.zeros((len(p), 8)), p, sigma_m=3e-6)
        return cal.observability(model, cal.Unknowns(model.theta0(), np.zeros(8), p), obs).condition_number

    rnd = cand[np.random.default_rng(8).choice(len(cand), 40, replace=False)]
    assert cond(cand[idx]) < cond(rnd)


@pytest.mark.parametrize("build, message", [
    (lambda: cal.Observations.make(np.zeros((3, 8)), np.zeros((2, 6))), r"pose_guess: expected \(3, 6\)"),
    (lambda: cal.Observations.make(np.full((2, 8), np.nan), np.zeros((2, 6))), "readings_m: contains non-finite"),
    (lambda: cal.Observations.make(np.zeros((2, 8)), np.zeros((2, 6)), sigma_m=0.0), "sigma_m: every reading"),
    (lambda: cal.Observations.make(np.zeros((2, 8)), np.zeros((2, 6)),
                                   external=[cal.PoseMeasurement(5, np.zeros(3), 1e-4)]), "pose 5: only 2 poses"),
    (lambda: cal.ParameterLayout(("frame_anchors", "wheels"), 8), "parameter group 'wheels'"),
    (lambda: cal.calibrate(cal.Model.of(ROBOT.geometry), cal.Observations.make(np.zeros((5, 8)), _poses(5))),
     "readings for .* unknowns: add poses"),
    (lambda: cal.calibrate(cal.Model.of(ROBOT.geometry), cal.Observations.make(np.zeros((40, 7)), _poses(40))),
     "readings for 7 cables, the robot has 8"),
    (lambda: cal.calibrate(cal.Model.of(ROBOT.geometry), cal.Observations.make(np.zeros((40, 8)), _poses(40)),
                           prior_weight=-1.0), "prior_weight"),
])
def test_bad_input_gives_a_one_line_error(build, message):
    with pytest.raises(cal.CalibrationError, match=message) as exc:
        build()
    assert "\n" not in str(exc.value)
