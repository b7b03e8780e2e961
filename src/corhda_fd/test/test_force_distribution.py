"""Force distribution: polygon method vs two QP solvers, equilibrium, bounds, infeasibility, continuity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import ConvexHull, HalfspaceIntersection

from corhda_fd.force_distribution import (
    align_null_bases,
    distribute,
    feasible_polygon,
    hold_distribution,
    null_space_decomposition,
    plan_distribution,
)
from corhda_fd.qp import least_violation_lp, qp_distribution
from corhda_kinematics import planner

F_MIN, F_MAX = 30.0, 350.0


def _residual(A, f, w):
    return np.abs(np.einsum("nij,nj->ni", A, f) + w).max(axis=1)


def test_polygon_equals_daqp_and_quadprog(dynamic_problems):
    A, w = dynamic_problems
    fd = distribute(A, w, F_MIN, F_MAX)
    qd = qp_distribution(A, w, F_MIN, F_MAX, solver="daqp")
    qq = qp_distribution(A, w, F_MIN, F_MAX, solver="quadprog")
    assert 50 < fd.feasible.sum() < len(fd.feasible), "want both feasible and infeasible samples"
    assert np.array_equal(fd.feasible, qd.feasible)
    assert np.array_equal(fd.feasible, qq.feasible)
    ok = fd.feasible
    assert np.abs(fd.tensions_n[ok] - qd.tensions_n[ok]).max() < 1e-6
    assert np.abs(fd.tensions_n[ok] - qq.tensions_n[ok]).max() < 1e-6


def test_polygon_equals_qp_on_random_matrices_all_active_sets():
    """Random structure matrices exercise every case: interior optimum, one active bound (edge), vertex."""
    rng = np.random.default_rng(21)
    n = 1500
    A = rng.normal(size=(n, 6, 8))
    f = rng.uniform(30.0, 350.0, (n, 8))
    f[: n // 2] = rng.uniform(35.0, 120.0, (n // 2, 8))
    w = -np.einsum("nij,nj->ni", A, f)
    w[::9] *= 40.0
    fd = distribute(A, w, F_MIN, F_MAX)
    qd = qp_distribution(A, w, F_MIN, F_MAX, solver="daqp")
    assert np.array_equal(fd.feasible, qd.feasible)
    ok = fd.feasible
    assert np.abs(fd.tensions_n[ok] - qd.tensions_n[ok]).max() < 1e-6
    tol = 1e-6
    active = ((fd.tensions_n[ok] < F_MIN + tol) | (fd.tensions_n[ok] > F_MAX - tol)).sum(axis=1)
    assert {0, 1, 2} <= set(active.tolist()), "each active-set size should occur"


def test_equilibrium_and_bounds_on_feasible_samples(dynamic_problems):
    A, w = dynamic_problems
    for method in ("min_norm", "weighted", "centroid"):
        fd = distribute(A, w, F_MIN, F_MAX, method=method)
        ok = fd.feasible
        assert _residual(A[ok], fd.tensions_n[ok], w[ok]).max() < 1e-8
        assert fd.tensions_n[ok].min() >= F_MIN - 1e-6 and fd.tensions_n[ok].max() <= F_MAX + 1e-6
        assert np.all(fd.margin_min_n[ok] >= 0.0) and np.all(fd.margin_max_n[ok] >= 0.0)
        assert np.allclose(fd.margin_min_n[ok], np.maximum(fd.tensions_n[ok].min(1) - F_MIN, 0.0), atol=1e-9)


def test_min_norm_is_the_least_norm_point_of_the_polygon(dynamic_problems):
    A, w = dynamic_problems
    fd = distribute(A, w, F_MIN, F_MAX)
    poly = feasible_polygon(A, w, F_MIN, F_MAX)
    ok = np.flatnonzero(fd.feasible)[:40]
    verts = poly.vertices_tension_n()
    for k in ok:
        v = verts[k, : poly.count[k]]
        assert np.linalg.norm(fd.tensions_n[k]) <= np.linalg.norm(v, axis=1).min() + 1e-9


def test_infeasible_detected_and_least_violation(dynamic_problems):
    A, w = dynamic_problems
    big = w[:30] * 5.0 + np.array([0.0, -3000.0, 0.0, 0.0, 0.0, 0.0])   # 3 kN down: beyond 4 x 350 N
    fd = distribute(A[:30], big, F_MIN, F_MAX)
    assert not fd.feasible.any()
    assert not qp_distribution(A[:30], big, F_MIN, F_MAX, "daqp").feasible.any()
    assert not qp_distribution(A[:30], big, F_MIN, F_MAX, "quadprog").feasible.any()
    f_lp, t_lp = least_violation_lp(A[:30], big, F_MIN, F_MAX)
    assert np.allclose(fd.violation_n.max(axis=1), t_lp, rtol=1e-7, atol=1e-6)
    assert _residual(A[:30], fd.tensions_n, big).max() < 1e-7      # equilibrium kept, bounds violated
    v = fd.violated_cables(0)
    assert v and all(1 <= d["cable"] <= 8 and d["by_n"] > 0 for d in v)
    f = fd.tensions_n[0]
    for d in v:
        i = d["cable"] - 1
        assert d["by_n"] == pytest.approx(F_MIN - f[i] if d["bound"] == "f_min" else f[i] - F_MAX)
    assert "infeasible" in fd.summary() and "cable" in fd.describe(0)
    no_lv = distribute(A[:30], big, F_MIN, F_MAX, least_violation=False)
    assert np.all(np.isnan(no_lv.tensions_n))


def test_solution_is_independent_of_the_null_space_basis(dynamic_problems):
    A, w = dynamic_problems
    rng = np.random.default_rng(11)
    t = rng.normal(size=(6, 6)) + 3 * np.eye(6)           # same equations, different QR basis of (T A)^T
    a2 = np.einsum("ij,njk->nik", t, A)
    w2 = w @ t.T
    for method in ("min_norm", "weighted", "centroid"):
        kw = {"weights": np.linspace(1, 2, 8), "reference_n": np.full(8, 60.0)} if method == "weighted" else {}
        f1 = distribute(A, w, F_MIN, F_MAX, method=method, **kw)
        f2 = distribute(a2, w2, F_MIN, F_MAX, method=method, **kw)
        assert np.array_equal(f1.feasible, f2.feasible)
        ok = f1.feasible
        assert np.abs(f1.tensions_n[ok] - f2.tensions_n[ok]).max() < 1e-6
        nb1 = null_space_decomposition(A, w).basis
        nb2 = null_space_decomposition(a2, w2).basis
        assert not np.allclose(nb1, nb2)                   # the bases really differ


def test_weighted_equals_weighted_qp(dynamic_problems):
    A, w = dynamic_problems
    c = np.array([1.0, 2.0, 1.5, 1.0, 3.0, 1.0, 0.5, 1.0])
    ref = np.full(8, 80.0)
    fd = distribute(A, w, F_MIN, F_MAX, method="weighted", weights=c, reference_n=ref)
    q = qp_distribution(A, w, F_MIN, F_MAX, "daqp", weights=c, reference_n=ref)
    assert np.array_equal(fd.feasible, q.feasible)
    assert np.abs(fd.tensions_n[fd.feasible] - q.tensions_n[fd.feasible]).max() < 1e-6


def test_polygon_vertices_and_centroid_match_scipy(dynamic_problems):
    A, w = dynamic_problems
    poly = feasible_polygon(A[:60], w[:60], F_MIN, F_MAX)
    cen = distribute(A[:60], w[:60], F_MIN, F_MAX, method="centroid")
    checked = 0
    for k in np.flatnonzero(cen.feasible):
        nb, fp = poly.null_basis[k], poly.particular_n[k]
        # G lambda <= h as scipy halfspaces [G, -h] . [lambda, 1] <= 0
        g = np.vstack([nb, -nb])
        h = np.concatenate([F_MAX - fp, fp - F_MIN])
        v = poly.vertices_lambda[k, : poly.count[k]]
        interior = v.mean(axis=0)
        if np.max(g @ interior - h) > -1e-6:
            continue                                       # degenerate polygon: no strict interior point
        hs = HalfspaceIntersection(np.hstack([g, -h[:, None]]), interior)
        hull = ConvexHull(hs.intersections)
        assert poly.count[k] == len(hull.vertices)
        # area and centroid by triangulation from scipy's vertex set
        pts = hs.intersections[hull.vertices]
        c0 = pts.mean(axis=0)
        tri_a, tri_c = [], []
        for i in range(len(pts)):
            a, b = pts[i], pts[(i + 1) % len(pts)]
            tri_a.append(0.5 * abs((a - c0)[0] * (b - c0)[1] - (a - c0)[1] * (b - c0)[0]))
            tri_c.append((a + b + c0) / 3)
        cen_ref = np.average(tri_c, axis=0, weights=tri_a)
        assert np.allclose(cen.lambda_n[k], cen_ref, atol=1e-6)
        assert hull.volume == pytest.approx(sum(tri_a), rel=1e-9)
        checked += 1
    assert checked > 10


def test_generic_qp_path_for_other_redundancy():
    rng = np.random.default_rng(2)
    for m in (7, 9):
        A = rng.normal(size=(80, 6, m))
        f = rng.uniform(40, 200, (80, m))
        w = -np.einsum("nij,nj->ni", A, f)
        w[::5] *= 30
        fd = distribute(A, w, F_MIN, F_MAX)                 # auto -> DAQP
        assert fd.backend == "daqp"
        q = qp_distribution(A, w, F_MIN, F_MAX, "quadprog")
        assert np.array_equal(fd.feasible, q.feasible) and 0 < fd.feasible.sum() < 80
        ok = fd.feasible
        assert np.abs(fd.tensions_n[ok] - q.tensions_n[ok]).max() < 1e-6
        assert _residual(A, fd.tensions_n, w).max() < 1e-6   # least-violation rows keep equilibrium too
        assert np.all(fd.violation_n[~ok].max(axis=1) > 0)
        with pytest.raises(ValueError, match="m - n = 2"):
            distribute(A, w, F_MIN, F_MAX, backend="polygon")
        with pytest.raises(ValueError, match="centroid"):
            distribute(A, w, F_MIN, F_MAX, method="centroid")


def test_singular_structure_matrix_is_flagged():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(3, 6, 5)) @ rng.normal(size=(3, 5, 8))        # rank 5
    w = -np.einsum("nij,nj->ni", A, np.full((3, 8), 100.0))
    fd = distribute(A, w, F_MIN, F_MAX)
    assert fd.singular.all() and not fd.feasible.any()
    assert "singular" in fd.describe(0)


def test_align_null_bases_makes_lambda_smooth(dynamic_problems):
    A, w = dynamic_problems
    s = np.linspace(0, 1, 200)[:, None, None]
    path = A[0] * (1 - s) + A[1] * s                                     # smooth family of matrices
    ns = null_space_decomposition(path, np.zeros((200, 6)))
    flips = np.where(np.random.default_rng(0).random(200) < 0.5, -1.0, 1.0)
    jumpy = ns.basis * flips[:, None, None]
    al = align_null_bases(jumpy)
    step = np.linalg.norm(np.diff(al, axis=0), axis=(1, 2))
    assert step.max() < 0.1 and np.linalg.norm(np.diff(jumpy, axis=0), axis=(1, 2)).max() > 1.0
    gram = np.einsum("nmi,nmj->nij", al, al)
    assert np.allclose(gram, np.eye(2), atol=1e-12)
    assert np.allclose(np.einsum("nij,njk->nik", path, al), 0.0, atol=1e-10)


def test_hold_at_workspace_centre(corhda):
    # O' at the frame-anchor centroid (x, z), mid height: the YAML home pose
    centre = list(getattr(corhda, "home_pose", [0.6, 1.1, 0.9, 0.0, 0.0, 0.0]))
    for ee in ("ee1", "ee2"):
        h = hold_distribution(corhda, ee, centre)
        assert h.feasible[0]
        assert h.tensions_n.min() >= corhda.tension.f_min_fd_n - 1e-9
        assert h.tensions_n.max() <= corhda.tension.f_max_n
        mass = corhda.ee(ee).mass_kg
        # vertical balance: sum of u_y f equals the weight
        from corhda_kinematics.ik import inverse_kinematics

        ik = inverse_kinematics(corhda.geometry, centre)
        assert np.dot(ik.unit[0, :, 1], h.tensions_n[0]) == pytest.approx(mass * 9.81, rel=1e-9)


def _cycle(robot, period_s=None, cycle_time_s=0.8):
    if period_s is not None:
        robot = dataclasses.replace(robot, period_s=period_s)
    law, _, dwell = planner.benchmark_law()
    return planner.plan_pick_and_place(robot, (0.30, 1.0, 0.5, 0, 0, 0), (0.45, 1.0, 1.15, 0, 0, 0),
                                       cycle_time_s=cycle_time_s, lift_height_m=0.1, law=law,
                                       dwell_pick_s=dwell, dwell_place_s=dwell)


def test_tensions_are_continuous_along_a_fast_cycle(corhda):
    """Lipschitz check: halving the sampling period halves the largest tension step.

    A jump (e.g. from a basis-dependent selection) would not shrink with the step.
    """
    coarse = _cycle(corhda)
    fine = _cycle(corhda, period_s=corhda.period_s / 2)
    for method in ("min_norm", "weighted", "centroid"):
        fc = plan_distribution(corhda, coarse.pose, coarse.twist, coarse.accel, ee="ee1", method=method)
        ff = plan_distribution(corhda, fine.pose, fine.twist, fine.accel, ee="ee1", method=method)
        assert fc.all_feasible and ff.all_feasible
        sc = np.abs(np.diff(fc.tensions_n, axis=0)).max()
        sf = np.abs(np.diff(ff.tensions_n, axis=0)).max()
        assert 1.6 < sc / sf < 2.5, (method, sc, sf)


def test_benchmark_cycle_verdicts_match_qp(corhda):
    plan = planner.benchmark_cycle(corhda)
    from corhda_fd.dynamics import total_wrench
    from corhda_kinematics.ik import inverse_kinematics

    ik = inverse_kinematics(corhda.geometry, plan.pose)
    w = total_wrench(corhda, "ee1", ik.rotation, plan.twist, plan.accel)
    fd = distribute(ik.structure_matrix, w, F_MIN, F_MAX)
    q = qp_distribution(ik.structure_matrix, w, F_MIN, F_MAX, "daqp")
    assert np.array_equal(fd.feasible, q.feasible)
    ok = fd.feasible
    assert np.abs(fd.tensions_n[ok] - q.tensions_n[ok]).max() < 1e-6
    assert _residual(ik.structure_matrix, fd.tensions_n, w).max() < 1e-7


def test_bad_inputs():
    A = np.zeros((2, 6, 8))
    with pytest.raises(ValueError, match="bounds"):
        distribute(A, np.zeros((2, 6)), 50.0, 10.0)
    with pytest.raises(ValueError, match="do not match"):
        distribute(A, np.zeros((3, 6)), 10.0, 50.0)
    with pytest.raises(ValueError, match="non-finite"):
        distribute(A + np.nan, np.zeros((2, 6)), 10.0, 50.0)
    with pytest.raises(ValueError, match="method"):
        distribute(A, np.zeros((2, 6)), 10.0, 50.0, method="fastest")
    with pytest.raises(ValueError, match="weights"):
        distribute(A, np.zeros((2, 6)), 10.0, 50.0, method="weighted", weights=np.ones(3))
    with pytest.raises(ValueError, match="no samples"):
        distribute(np.zeros((0, 6, 8)), np.zeros((0, 6)), 10.0, 50.0)
