"""Swivel-pulley IK, J and J_dot (Eqs. 2.3-2.37) and the pose validator."""

from __future__ import annotations

import numpy as np
import pytest

from corhda_kinematics.ik import (
    InverseKinematicsError,
    cable_lengths,
    cable_pair_distances,
    check_pose,
    check_poses,
    frame_violations,
    inverse_kinematics,
    inverse_kinematics_rot,
    jacobian_dot,
    length_accelerations,
    length_rates,
    point_anchor_lengths,
    pulley_rates,
    segment_distances,
)
from corhda_kinematics.rotation import cross, rotation_matrix

CENTRE = np.array([0.6, 1.1, 0.9, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def geo(corhda):
    return corhda.geometry


@pytest.fixture(scope="module")
def poses(random_poses):
    """Level and tilted poses between the pulley layers, plus low ones where the lower
    cables' anchors B_5..8 are below their pulleys (the other branch of Eq. 2.14's evaluation)."""
    rng = np.random.default_rng(7)
    low = random_poses(rng, 6, tilt=0.3) - [0.0, 0.45, 0.0, 0.0, 0.0, 0.0]
    return np.vstack([random_poses(rng, 12, tilt=0.0), random_poses(rng, 24, tilt=0.35), low])


# ---------------------------------------------------------------------------------------
# finite kinematics


def test_models_sanity_vector(geo):
    """models.md 3.2: pulley-free lengths 969.6 / 967.8 mm and unit vectors at p = (600, 1100, 900) mm."""
    l0 = point_anchor_lengths(geo, CENTRE)[0]
    np.testing.assert_allclose(l0[:4], 0.9696, atol=5e-5)
    np.testing.assert_allclose(l0[4:], 0.9678, atol=5e-5)
    rho0 = inverse_kinematics(geo, CENTRE).rho0_m[0]
    u0 = rho0 / np.linalg.norm(rho0, axis=1, keepdims=True)
    np.testing.assert_allclose(u0[0], [-0.5053, 0.3610, -0.7838], atol=1e-4)
    np.testing.assert_allclose(u0[4], [-0.5166, -0.2583, -0.8163], atol=1e-4)


def test_wrap_angles_at_centre(geo):
    """models.md 1.3 item 5: alpha ~ 113 deg (cable 1) and ~ 106 deg (cable 5) with r = 20 mm."""
    ik = inverse_kinematics(geo, CENTRE)
    alpha = np.degrees(ik.wrap_rad[0])
    assert alpha[0] == pytest.approx(113.0, abs=1.0)
    assert alpha[4] == pytest.approx(106.0, abs=1.0)
    assert np.all((alpha > 90.0) & (alpha < 180.0))       # the [90, 180] deg range of L658
    assert np.all(ik.lengths_m > ik.straight_m)


def test_pulley_geometry_is_tangent(geo, poses):
    """A_i on the pulley circle, rho_i tangent there, both in the pulley plane (Eqs. 2.9, 2.18)."""
    ik = inverse_kinematics(geo, poses)
    r = geo.pulley_radius_m[None, :, None]
    centre = geo.frame_anchors_m[None] + r * ik.pulley_i_axis
    radial = ik.exit_points_m - centre
    np.testing.assert_allclose(np.linalg.norm(radial, axis=-1), np.broadcast_to(geo.pulley_radius_m, radial.shape[:2]),
                               atol=1e-12)
    np.testing.assert_allclose(np.sum(radial * ik.unit, -1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(ik.rho0_m * ik.pulley_k_axis, -1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(ik.unit * ik.pulley_k_axis, -1), 0.0, atol=1e-12)
    np.testing.assert_allclose(ik.exit_points_m - ik.anchor_world_m, ik.straight_m[..., None] * ik.unit, atol=1e-12)
    # Eq. 2.7 and item 3 of models.md 1.3
    cg, sg = np.cos(ik.gamma_rad)[..., None], np.sin(ik.gamma_rad)[..., None]
    np.testing.assert_allclose(ik.unit, -sg * ik.pulley_i_axis + cg * ik.swivel_axis[None], atol=1e-12)
    i_p = np.cos(ik.swivel_rad)[..., None] * geo.pulley_i_axis - np.sin(ik.swivel_rad)[..., None] * geo.pulley_k_axis
    np.testing.assert_allclose(i_p, ik.pulley_i_axis, atol=1e-12)


def test_wrap_root_is_the_tangency_of_the_arc_length(geo, poses):
    """Second route to Eq. 2.14's root: along the arc, L(beta) = r beta + |B_i - A(beta)| has
    L' = r (1 - t(beta) . e(beta)) >= 0 (t the arc tangent, e the chord direction); the physical
    exit point is where the chord leaves tangentially, L'(alpha) = 0 and L(alpha) = l_i. At the
    other root of the quadratic Eq. 2.13 the chord points backwards: L' = 2 r."""
    ik = inverse_kinematics(geo, poses[::3])
    h = 1e-6
    for n in range(ik.num_samples):
        for i in range(geo.frame_anchors_m.shape[0]):
            r = geo.pulley_radius_m[i]
            c = geo.frame_anchors_m[i] + r * ik.pulley_i_axis[n, i]
            ip, jp = ik.pulley_i_axis[n, i], geo.swivel_axis[i]
            b = ik.anchor_world_m[n, i]

            def length(beta, c=c, ip=ip, jp=jp, b=b, r=r):
                return r * beta + np.linalg.norm(b - (c - r * np.cos(beta) * ip + r * np.sin(beta) * jp))

            alpha = ik.wrap_rad[n, i]
            assert length(alpha) == pytest.approx(ik.lengths_m[n, i], abs=1e-12)
            assert (length(alpha + h) - length(alpha - h)) / (2 * h) == pytest.approx(0.0, abs=1e-7)
            # other root: t1 t2 = -1 - 2 r / (rho0 . i_p) for t^2 - 2 q t - 2 r / (rho0 . i_p) - 1 = 0
            t1 = np.tan(ik.gamma_rad[n, i] / 2)
            t2 = (-1.0 - 2.0 * r / ik.rho0_dot_i_m[n, i]) / t1
            alpha2 = np.pi - 2.0 * np.arctan(t2)
            assert (length(alpha2 + h) - length(alpha2 - h)) / (2 * h) == pytest.approx(2 * r, abs=1e-7)


def test_zero_radius_is_the_point_anchor_model(poses, point_anchor_geometry):
    g0 = point_anchor_geometry(0.0)
    ik = inverse_kinematics(g0, poses)
    np.testing.assert_allclose(ik.lengths_m, point_anchor_lengths(g0, poses), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ik.straight_m, ik.lengths_m, atol=1e-15)
    np.testing.assert_allclose(ik.exit_points_m, np.broadcast_to(g0.frame_anchors_m, ik.exit_points_m.shape),
                               atol=1e-14)
    # the limit r -> 0 of the pulley model: |l(r) - l(0)| = O(r)
    for r in (1e-3, 1e-5, 1e-7):
        lr = cable_lengths(point_anchor_geometry(r), poses)
        assert np.max(np.abs(lr - ik.lengths_m)) < 3.0 * r


def test_mirror_symmetry_of_corhda(geo, poses):
    """x -> 1.2 - x maps cables 1<->4, 2<->3, 5<->8, 6<->7; z -> 1.8 - z maps 1<->2, 3<->4, 5<->6, 7<->8."""
    ik = inverse_kinematics(geo, poses)
    mx = poses * [-1, 1, 1, 1, -1, -1] + [1.2, 0, 0, 0, 0, 0]       # M R M with M = diag(-1, 1, 1)
    mz = poses * [1, 1, -1, -1, -1, 1] + [0, 0, 1.8, 0, 0, 0]       # M = diag(1, 1, -1)
    for mirrored, perm in ((mx, [3, 2, 1, 0, 7, 6, 5, 4]), (mz, [1, 0, 3, 2, 5, 4, 7, 6])):
        ikm = inverse_kinematics(geo, mirrored)
        np.testing.assert_allclose(ikm.lengths_m[:, perm], ik.lengths_m, atol=1e-12)
        np.testing.assert_allclose(ikm.wrap_rad[:, perm], ik.wrap_rad, atol=1e-12)
        np.testing.assert_allclose(np.abs(ikm.swivel_rad[:, perm]), np.abs(ik.swivel_rad), atol=1e-12)
    # the sanity pose is on both symmetry planes: all upper and all lower cables are equal
    lc = cable_lengths(geo, CENTRE)[0]
    assert np.ptp(lc[:4]) < 1e-12 and np.ptp(lc[4:]) < 1e-12


def test_batched_equals_per_sample_and_rotation_input(geo, poses):
    ik = inverse_kinematics(geo, poses)
    for n in (0, 5, 30):
        one = inverse_kinematics(geo, poses[n])
        np.testing.assert_array_equal(one.lengths_m[0], ik.lengths_m[n])
        np.testing.assert_array_equal(one.jacobian[0], ik.jacobian[n])
    ikr = inverse_kinematics_rot(geo, poses[:, :3], rotation_matrix(poses[:, 3:]))
    np.testing.assert_allclose(ikr.lengths_m, ik.lengths_m, atol=1e-14)
    assert ik.lengths_m.shape == (len(poses), 8) and ik.jacobian.shape == (len(poses), 8, 6)
    assert ik.structure_matrix.shape == (len(poses), 6, 8)


def test_bench2_point_anchors_on_axis(bench2):
    """The two-winch bench (r = 0, EE on both swivel axes) is regular in the point-anchor model."""
    g = bench2.geometry
    ik = inverse_kinematics(g, [0.0, 1.3, 0.0, 0, 0, 0])
    np.testing.assert_allclose(ik.lengths_m[0], [2.6 - 1.32, 1.28], atol=1e-12)
    np.testing.assert_allclose(ik.unit[0], [[0, 1, 0], [0, -1, 0]], atol=1e-12)
    np.testing.assert_allclose(length_rates(ik, [0, 1, 0, 0, 0, 0])[0], [-1.0, 1.0], atol=1e-12)
    assert check_pose(g, [0.0, 1.3, 0.0, 0, 0, 0]) == []


# ---------------------------------------------------------------------------------------
# differential kinematics against central finite differences


@pytest.mark.parametrize("radius", [None, 0.0])
def test_jacobian_against_finite_differences(poses, radius, corhda, point_anchor_geometry, path_pose):
    g = corhda.geometry if radius is None else point_anchor_geometry(radius)
    h = 1e-6
    ik = inverse_kinematics(g, poses)
    for n, x in enumerate(poses):
        fd = np.empty((8, 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = 1.0
            lp = cable_lengths(g, path_pose(x, e, 0 * e, h))[0]
            lm = cable_lengths(g, path_pose(x, e, 0 * e, -h))[0]
            fd[:, k] = (lp - lm) / (2 * h)
        np.testing.assert_allclose(ik.jacobian[n], fd, atol=2e-8)
    # structure: J = -[u, b x u], A = -J^T
    np.testing.assert_allclose(ik.jacobian[..., :3], -ik.unit, atol=0)
    np.testing.assert_allclose(ik.jacobian[..., 3:], -cross(ik.b_world_m, ik.unit), atol=1e-15)
    np.testing.assert_allclose(ik.structure_matrix, -np.swapaxes(ik.jacobian, 1, 2), atol=0)


@pytest.mark.parametrize("radius", [None, 0.0])
def test_jacobian_dot_and_length_accelerations(poses, radius, corhda, point_anchor_geometry, path_pose):
    """Eq. 2.36 against dJ/dt and Eq. 2.35 against d^2 l/dt^2, both by central differences."""
    g = corhda.geometry if radius is None else point_anchor_geometry(radius)
    rng = np.random.default_rng(8)
    twist = rng.normal(size=(len(poses), 6)) * [2, 2, 2, 3, 3, 3]
    accel = rng.normal(size=(len(poses), 6)) * [50, 50, 50, 40, 40, 40]
    ik = inverse_kinematics(g, poses)
    jd = jacobian_dot(ik, g, twist)
    la = length_accelerations(ik, g, twist, accel)
    np.testing.assert_allclose(la, np.einsum("nmk,nk->nm", ik.jacobian, accel) + np.einsum("nmk,nk->nm", jd, twist))
    h1, h2 = 1e-6, 1e-4
    for n, x in enumerate(poses):
        v, a = twist[n], accel[n]
        jp = inverse_kinematics(g, path_pose(x, v, a, h1)).jacobian[0]
        jm = inverse_kinematics(g, path_pose(x, v, a, -h1)).jacobian[0]
        np.testing.assert_allclose(jd[n], (jp - jm) / (2 * h1), atol=1e-6)
        lp, l0, lm = (cable_lengths(g, path_pose(x, v, a, t))[0] for t in (h2, 0.0, -h2))
        np.testing.assert_allclose(la[n], (lp - 2 * l0 + lm) / h2**2, atol=2e-4, rtol=1e-6)
        np.testing.assert_allclose(length_rates(ik, twist)[n], (lp - lm) / (2 * h2), atol=1e-5 * np.abs(v).max())


def test_pulley_rates_against_finite_differences(geo, poses, path_pose):
    """Eq. 2.20 (phi_dot), Eq. 2.24 (alpha_dot = -gamma_dot), Eq. 2.37 (u_dot)."""
    rng = np.random.default_rng(9)
    twist = rng.normal(size=(len(poses), 6))
    ik = inverse_kinematics(geo, poses)
    rates = pulley_rates(ik, geo, twist)
    h = 1e-6
    for n, x in enumerate(poses):
        zero = np.zeros(6)
        p = inverse_kinematics(geo, path_pose(x, twist[n], zero, h))
        m = inverse_kinematics(geo, path_pose(x, twist[n], zero, -h))
        np.testing.assert_allclose(rates.swivel_rate_radps[n], (p.swivel_rad - m.swivel_rad)[0] / (2 * h), atol=1e-6)
        np.testing.assert_allclose(rates.wrap_rate_radps[n], (p.wrap_rad - m.wrap_rad)[0] / (2 * h), atol=1e-6)
        np.testing.assert_allclose(rates.unit_dot[n], (p.unit - m.unit)[0] / (2 * h), atol=1e-6)
    # u_dot is normal to u (unit vector)
    np.testing.assert_allclose(np.sum(rates.unit_dot * ik.unit, -1), 0.0, atol=1e-12)


def test_bad_inputs_raise(geo):
    with pytest.raises(InverseKinematicsError, match="shape"):
        inverse_kinematics(geo, np.zeros(5))
    with pytest.raises(InverseKinematicsError, match="not finite"):
        inverse_kinematics(geo, [0.6, np.nan, 0.9, 0, 0, 0])
    ik = inverse_kinematics(geo, np.tile(CENTRE, (3, 1)))
    with pytest.raises(InverseKinematicsError, match="samples"):
        length_rates(ik, np.zeros((2, 6)))
    # B_1 inside its pulley circle: 10 mm beside A_0,1 in the pulley plane
    a0, b1 = geo.frame_anchors_m[0], geo.ee_anchors_m[0]
    p_in = a0 + 0.01 * geo.pulley_i_axis[0] - b1
    with pytest.raises(InverseKinematicsError, match="cable 1: EE anchor B inside the pulley circle"):
        inverse_kinematics(geo, [*p_in, 0, 0, 0])


# ---------------------------------------------------------------------------------------
# validator and interference


@pytest.mark.slow  # ~3 s
def test_segment_distances_against_sampling():
    rng = np.random.default_rng(10)
    p0, p1, q0, q1 = (rng.normal(size=(200, 3)) for _ in range(4))
    q1[:20] = q0[:20] + (p1[:20] - p0[:20]) * 0.7        # parallel segments
    q1[20:30] = q0[20:30]                                 # degenerate (point) segments
    d = segment_distances(p0, p1, q0, q1)
    s = np.linspace(0.0, 1.0, 401)
    for k in range(200):
        a = p0[k] + s[:, None] * (p1[k] - p0[k])
        b = q0[k] + s[:, None] * (q1[k] - q0[k])
        brute = np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1))
        assert d[k] <= brute + 1e-12
        assert d[k] == pytest.approx(brute, abs=5e-3)
    # crossing segments touch
    assert segment_distances(np.array([-1.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0, -1.0, 0.002]),
                             np.array([0, 1.0, 0.002])) == pytest.approx(0.002)


def test_check_poses_reasons(geo, point_anchor_geometry):
    assert check_pose(geo, CENTRE) == []
    assert "non-finite pose" in check_pose(geo, [0.6, np.inf, 0.9, 0, 0, 0])[0]
    assert any("outside the frame box" in r for r in check_pose(geo, [1.5, 1.1, 0.9, 0, 0, 0]))
    # B_1 on the swivel axis of cable 1 (below the pulley)
    p_axis = np.array([0.05, 1.0, 0.1245]) - geo.ee_anchors_m[0]
    assert any(r.startswith("cable 1: singular wrap") for r in check_pose(geo, [*p_axis, 0, 0, 0]))
    # point anchors: B_1 at A_0,1 -> zero straight length
    g0 = point_anchor_geometry(0.0)
    p_on = geo.frame_anchors_m[0] - geo.ee_anchors_m[0]
    assert any("cable 1: non-positive straight length" in r for r in check_pose(g0, [*p_on, 0, 0, 0]))
    # strong tilt about y makes cables 1/5 and 3/7 cross (Eq. 2.57)
    reasons = check_pose(geo, [0.6, 1.1, 0.9, 0.0, 1.5, 0.0])
    assert any(r.startswith("cables 1 and 5 interfere") for r in reasons)
    assert check_pose(geo, [1.5, 1.1, 0.9, 0, 0, 0], check_frame=False) == []


def test_interference_flag_matches_distances(geo, random_poses):
    rng = np.random.default_rng(12)
    x = random_poses(rng, 60, tilt=1.4)
    chk = check_poses(geo, x, check_frame=False)
    ik = inverse_kinematics(geo, x)
    d = cable_pair_distances(ik)
    np.testing.assert_allclose(chk.min_cable_distance_m, d.min(axis=1))
    flagged = np.array([any("interfere" in r for r in rs) for rs in chk.reasons])
    np.testing.assert_array_equal(flagged, d.min(axis=1) <= geo.cable_diameter_m)
    assert chk.ok.shape == (60,) and chk.closest_cables.min() >= 1


def test_outside_frame_mask_is_the_frame_reason(geo, random_poses):
    """outside_frame (vectorised, every IK) flags exactly the poses check_poses gives a frame reason."""
    rng = np.random.default_rng(21)
    x = random_poses(rng, 400, tilt=0.4)
    x[:, :3] += rng.uniform(-0.9, 0.9, (400, 3))             # many O' and B_i across the frame walls
    ik = inverse_kinematics(geo, x)
    chk = check_poses(geo, x)
    framed = np.array([any("frame box" in r for r in rs) for rs in chk.reasons])
    assert 50 < ik.outside_frame.sum() < 390
    np.testing.assert_array_equal(ik.outside_frame, framed)
    o_out, b_out = frame_violations(geo, x[:, :3], ik.anchor_world_m)
    np.testing.assert_array_equal(ik.outside_frame, o_out | b_out.any(1))
    inside = x[~ik.outside_frame]
    assert inverse_kinematics(geo, inside, require_in_frame=True).num_samples == len(inside)
    first = int(np.flatnonzero(ik.outside_frame)[0])
    with pytest.raises(InverseKinematicsError, match=f"sample {first}: not a pose of the robot"):
        inverse_kinematics(geo, x, require_in_frame=True)


def test_check_poses_blocks_agree_with_one_by_one(geo, random_poses, monkeypatch):
    """check_poses works in blocks (bounded memory); the verdicts are those of single poses."""
    import corhda_kinematics.ik as ik_mod

    rng = np.random.default_rng(4)
    x = random_poses(rng, 50, tilt=1.2)
    x[::7, :3] += 0.8
    x[3, 3] = 5e3                                              # wound-up angle: its own reason
    monkeypatch.setattr(ik_mod, "CHECK_BLOCK", 8)
    chk = check_poses(geo, x)
    for k in range(50):
        assert list(chk.reasons[k]) == check_pose(geo, x[k]), k
    assert chk.reasons[3] == (f"Euler angles {x[3, 3:].tolist()} beyond +-1000 rad",)
