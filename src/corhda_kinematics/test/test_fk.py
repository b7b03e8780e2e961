"""Forward kinematics: FK(IK(x)) = x, convergence report, failures are errors."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_kinematics.fk import ForwardKinematicsError, default_seed, forward_kinematics
from corhda_kinematics.ik import cable_lengths


def test_default_seed_is_the_workspace_centre(corhda):
    np.testing.assert_allclose(default_seed(corhda.geometry), [0.6, 1.15, 0.9, 0, 0, 0], atol=1e-12)


@pytest.mark.parametrize("tilt", [0.0, 0.4])
def test_fk_inverts_ik(corhda, random_poses, tilt):
    g = corhda.geometry
    rng = np.random.default_rng(21)
    for x in random_poses(rng, 10, tilt=tilt):
        res = forward_kinematics(g, cable_lengths(g, x)[0])
        np.testing.assert_allclose(res.pose, x, atol=1e-9)
        assert res.converged and res.residual_norm_m < 1e-9
        assert 1 <= res.iterations <= 50 and res.function_evaluations >= res.iterations
        np.testing.assert_allclose(res.residual_m, cable_lengths(g, res.pose)[0] - cable_lengths(g, x)[0], atol=1e-15)


def test_fk_point_anchor_model_and_seed(point_anchor_geometry):
    g = point_anchor_geometry(0.0)
    x = np.array([0.45, 1.05, 1.2, 0.1, -0.2, 0.25])
    res = forward_kinematics(g, cable_lengths(g, x)[0], seed=[0.5, 1.1, 1.1, 0, 0, 0])
    np.testing.assert_allclose(res.pose, x, atol=1e-9)


def test_fk_noisy_lengths_converge_to_least_squares(corhda):
    g = corhda.geometry
    x = np.array([0.7, 1.1, 0.8, 0.05, 0.0, -0.1])
    noise = np.random.default_rng(3).normal(scale=1e-7, size=8)
    res = forward_kinematics(g, cable_lengths(g, x)[0] + noise)
    assert np.max(np.abs(res.pose - x)) < 1e-5
    assert 0.0 < res.residual_norm_m < 1e-6


def test_fk_failures_are_errors(corhda):
    g = corhda.geometry
    lengths = cable_lengths(g, [0.6, 1.1, 0.9, 0, 0, 0])[0]
    with pytest.raises(ForwardKinematicsError, match="did not converge"):
        forward_kinematics(g, lengths * 1.4)            # inconsistent lengths: no pose fits
    with pytest.raises(ForwardKinematicsError, match="expected 8"):
        forward_kinematics(g, lengths[:7])
    with pytest.raises(ForwardKinematicsError, match="finite"):
        forward_kinematics(g, np.where(np.arange(8) == 3, np.nan, lengths))
    with pytest.raises(ForwardKinematicsError, match="seed"):
        forward_kinematics(g, lengths, seed=[0, 0, 0])


def test_max_cable_lengths_bound_every_pose_in_the_frame(corhda, random_poses):
    """The length bound FK rejects beyond holds for poses sampled over the whole frame box."""
    from corhda_kinematics.fk import max_cable_lengths
    from corhda_kinematics.ik import check_poses, inverse_kinematics

    geo = corhda.geometry
    rng = np.random.default_rng(8)
    x = np.concatenate([rng.uniform(geo.frame_min_m, geo.frame_max_m, (4000, 3)), rng.uniform(-1.5, 1.5, (4000, 3))],
                       axis=1)
    lengths = []
    for k in range(0, 4000, 500):                              # poses with some B_i in a pulley circle are skipped
        chk = check_poses(geo, x[k:k + 500], check_frame=True)
        ok = np.array([not any("inside the pulley" in r for r in rs) for rs in chk.reasons])
        ik = inverse_kinematics(geo, x[k:k + 500][ok])
        lengths.append(ik.lengths_m[~ik.outside_frame])
    lengths = np.concatenate(lengths)
    bound = max_cable_lengths(geo)
    assert len(lengths) > 300 and np.all(lengths <= bound)
    assert np.all(lengths.max(axis=0) > 0.7 * bound)           # and it is not loose by far


@pytest.mark.parametrize("kwargs,match", [
    (dict(residual_tol_m=float("inf")), "residual_tol_m"), (dict(residual_tol_m=0.0), "residual_tol_m"),
    (dict(max_iterations=0), "max_iterations"), (dict(seed=[5, 5, 5, 0, 0, 0]), "seed: O'"),
])
def test_fk_arguments_are_checked_before_solving(corhda, kwargs, match):
    lengths = cable_lengths(corhda.geometry, [0.6, 1.1, 0.9, 0, 0, 0])[0]
    with pytest.raises(ForwardKinematicsError, match=match):
        forward_kinematics(corhda.geometry, lengths, **kwargs)
