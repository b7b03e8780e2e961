"""The validation suite (corhda_eval.validation, in parts): scenario files, the thesis data, the
trajectories against Table 5.16, and the CI subset of the qualitative claims of issue [S7]
under the thesis-like mismatch profile:

- HC-e keeps every cable >= f_min on a slow path where the IKC does not;
- HC-e's id2 on the force-controlled cables stays < 10 % on a slow path;
- on the two-winch bench, HC-e tracks a constant force within the thesis's 5.2 %, and without
  the friction model the Up force comes out high and the Dw force low (L1446).
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from corhda_eval import validation as V
from corhda_eval.validation import markdown, scenarios, trajectories
from corhda_fd.force_distribution import plan_distribution
from corhda_kinematics.ik import check_poses
from corhda_kinematics.robot import load_robot


@pytest.fixture(scope="module")
def thesis():
    return V.load_yaml("thesis_tables")


@pytest.fixture(scope="module")
def paths():
    return V.load_yaml("paths")


def test_every_validation_scenario_file_loads_and_a_bad_one_is_one_line(tmp_path):
    for path in sorted(scenarios.default_scenario_dir().glob("*.yaml")):
        assert V.load_yaml(path.stem) == yaml.safe_load(path.read_text()), path
    (tmp_path / "list.yaml").write_text("- 1\n")
    with pytest.raises(V.ValidationError, match=r"list.yaml: top level: expected a mapping, got \[1\]$"):
        V.load_yaml("list", tmp_path)
    (tmp_path / "bad.yaml").write_text("paths: [\n")
    with pytest.raises(V.ValidationError, match=r"bad.yaml: invalid YAML: ") as e:
        V.load_yaml("bad", tmp_path)
    assert "\n" not in str(e.value)
    with pytest.raises(V.ValidationError, match=r"^cannot read scenario file .*none.yaml"):
        V.load_yaml("none", tmp_path)


def test_thesis_tables_are_complete_and_match_table_5_16(thesis, paths):
    tests = thesis["corhda_tests"]
    assert sorted(tests) == sorted(thesis["table_5_16"]) and len(tests) == 20
    for t, tt in tests.items():
        for key in ("id1_ik", "id1_hc", "id2_ik", "id2_hc", "id3_ik", "id3_hc", "id4_ik", "id4_hc"):
            assert len(tt[key]) == 8, (t, key)
        # the FC cables marked in the source are those of Table 5.16's path
        expected = {"1": [7, 8], "2": [5, 6], "3": [5, 6, 7, 8], "4": [5, 6, 7, 8], "5": [5, 6]}[t[0]]
        assert tt["fc_cables"] == expected, t
    # spot checks against control.md 4.3.3 / 4.3.4
    assert tests["15"]["id2_hc"][5] == 38.5 and tests["15"]["id1_hc"][1] == 12.9
    assert thesis["table_5_38"]["rows"]["eps_mean_mm"][3] == 5.05
    assert thesis["table_5_12"]["rows"]["fp_actDw"]["id2"][0] == 13.4
    # every Table 5.16 test belongs to exactly one scenario path
    listed = [t for p in paths["paths"].values() for t in p["tests"]]
    assert sorted(listed) == sorted(tests)


def test_rectilinear_trajectories_hit_the_table_5_16_peaks(thesis, paths):
    legend = thesis["table_5_16"]
    for pid, p in paths["paths"].items():
        for t in p["tests"]:
            v, a = legend[t]["v_max_mps"], legend[t]["a_max_mps2"]
            tr = V.path_test_trajectory(paths, pid, v, a, 1)
            pk = tr.peaks()
            assert pk["v_mps"] == pytest.approx(v, rel=0.01), t
            if p["type"] == "line":
                assert pk["a_mps2"] == pytest.approx(a, rel=0.01), t
                np.testing.assert_allclose(tr.poses[0], tr.poses[-1], atol=1e-12)      # back at the start
            else:
                assert pk["v_mps"] ** 2 / pk["a_mps2"] == pytest.approx(0.30, abs=0.005), t
                np.testing.assert_allclose(tr.poses[-1], tr.poses[0], atol=1e-9)       # whole revolutions
            # the velocity integrates to the motion (samples and derivatives consistent)
            x = tr.poses[0, 0] + np.concatenate([[0.0], np.cumsum(0.5 * (tr.twist[1:, 0] + tr.twist[:-1, 0]))
                                                 * tr.period_s])
            assert np.max(np.abs(x - tr.poses[:, 0])) < 2e-5, t          # 0.1 % of timing error: 0.5 mm


def test_path_5_rotates_as_the_thesis_describes(thesis, paths):
    tr = V.path_test_trajectory(paths, "5", 0.4, 0.6, 1)
    eps = tr.poses[:, 3:]
    assert eps[:, 0].min() == pytest.approx(-0.25) and eps[:, 0].max() == pytest.approx(0.25)
    assert eps[:, 2].min() == pytest.approx(-0.15) and eps[:, 2].max() == pytest.approx(0.15)
    assert np.all(tr.poses[:, 0] < 0.6 - 0.01)                  # inside the 5,6 region


def test_every_path_is_valid_and_force_feasible_at_its_fastest_test(thesis, paths):
    robot = load_robot("corhda")
    legend = thesis["table_5_16"]
    for pid, p in paths["paths"].items():
        t = p["tests"][-1]
        tr = V.path_test_trajectory(paths, pid, legend[t]["v_max_mps"], legend[t]["a_max_mps2"], 1)
        ck = check_poses(robot.geometry, tr.poses[::5])
        assert ck.ok.all(), (t, ck.reasons[int(np.argmin(ck.ok))])
        fd = plan_distribution(robot, tr.poses[::5], tr.twist[::5], tr.accel[::5], ee=paths["ee"])
        assert fd.all_feasible, (t, fd.summary())


def test_accuracy_grid_has_71_feasible_points():
    cfg = V.load_yaml("accuracy_grid")
    pts = V.grid_points(cfg)
    assert pts.shape == (71, 3)
    assert len(np.unique(pts[:, 1])) == 3
    order = trajectories.serpentine(pts)
    assert sorted(map(tuple, order)) == sorted(map(tuple, pts))
    robot = load_robot("corhda")
    poses = np.concatenate([pts - np.asarray(robot.geometry.pick_offset_m), np.zeros((71, 3))], axis=1)
    for dy in (0.0, cfg["approach"]["retract_m"]):
        q = poses.copy()
        q[:, 1] += dy
        assert plan_distribution(robot, q, ee=cfg["ee"]).all_feasible
        assert check_poses(robot.geometry, q).ok.all()


def test_derive_profile_changes_only_what_is_asked():
    base = V.derive_profile("thesis_like", {}, "same")
    p = V.derive_profile("thesis_like", {"robot_overrides.cable.axial_stiffness_n": 5.0e4, "friction.scale": 1.3},
                         "soft")
    assert p.robot.cable.axial_stiffness_n == 5.0e4 and p.friction.scale == 1.3
    assert base.robot.cable.axial_stiffness_n == 8.0e4
    np.testing.assert_array_equal(p.robot.geometry.frame_anchors_m, base.robot.geometry.frame_anchors_m)
    robot = load_robot("corhda")
    ch = V.sensitivity_changes("ee_inertia_scale", 2.0, robot, "ee2")
    q = V.derive_profile("thesis_like", ch, "heavy")
    np.testing.assert_allclose(q.robot.ee("ee2").inertia_kgm2, 2.0 * np.asarray(robot.ee("ee2").inertia_kgm2))
    with pytest.raises(Exception, match="not a key"):
        V.derive_profile("thesis_like", {"robot_overrides.cable.no_such_key": 1.0}, "bad")
    with pytest.raises(V.ValidationError, match="unknown parameter"):
        V.sensitivity_changes("colour", 1.0, robot, "ee2")


def test_triangle_wave_and_bench_motion():
    t = np.arange(0, 10.0, 1e-3)
    f = V.triangle_wave(t, 50.0, 150.0, 25.0)
    assert f[0] == 50.0 and f.max() == pytest.approx(150.0) and f.min() == pytest.approx(50.0)
    np.testing.assert_allclose(np.abs(np.diff(f)) / 1e-3, 25.0, atol=1e-6)
    y, yd, ydd, up, dw = V.bench_motion(0.8, 1.0, 0.5, 0.3)
    assert yd[up].max() == pytest.approx(3.6, rel=0.01) and ydd[up].max() == pytest.approx(19.8, rel=0.01)
    assert y.max() == pytest.approx(1.8) and y[0] == y[-1] == 0.8
    assert yd[dw].min() == pytest.approx(-3.6, rel=0.01) and not (up & dw).any()


# ------------------------------------------------------------------------------------
# CI subset of the qualitative claims (closed loop, thesis-like mismatch)


@pytest.fixture(scope="module")
def slow_runs(paths, thesis):
    """Test 11 (path 1, 0.8 m/s, 2.1 m/s^2), one cycle, HC-e and IKC."""
    log = V.Log(verbose=False)
    v, a = thesis["table_5_16"]["11"]["v_max_mps"], thesis["table_5_16"]["11"]["a_max_mps2"]
    return {k: V.run_path_test(paths, "1", "11", k, v, a, 1, log)[0] for k in ("hce", "ikc")}


def test_hce_keeps_every_cable_above_f_min_where_the_ikc_does_not(slow_runs):
    f_min = load_robot("corhda").tension.f_min_n
    assert slow_runs["hce"].status == "finished" and slow_runs["ikc"].status == "finished"
    assert slow_runs["hce"].min_true.min() >= f_min
    assert slow_runs["ikc"].min_true.min() < f_min
    assert np.all(slow_runs["hce"].id3 == 0.0) and np.nanmax(slow_runs["ikc"].id3) > 10.0


def test_hce_force_controlled_id2_below_10_percent_on_a_slow_path(slow_runs, thesis):
    s = slow_runs["hce"]
    fc = markdown._thesis_fc_mask(thesis["corhda_tests"]["11"])
    np.testing.assert_array_equal(s.fc, fc)                    # the pair of Table 5.16 (7, 8)
    assert s.max_over(s.id2, fc) < 10.0
    assert s.max_over(s.id2, fc) < 0.25 * np.nanmax(slow_runs["ikc"].id2[fc])
    assert s.estimate_stop is None                             # the armed slack stop would not trip


@pytest.mark.slow  # ~3-5 s of bench simulation
def test_bench_constant_force_and_the_friction_asymmetry():
    cfg = V.load_yaml("bench")
    log = V.Log(verbose=False)
    res = {k: V.run_bench_case(cfg, k, "loadcell", 1.0, lambda t: np.full(t.shape, 50.0), 0.8, 1.0, log, k)
           for k in ("hce", "hce_nofriction")}
    assert max(res["hce"]["up"]["id2"], res["hce"]["dw"]["id2"]) < 5.2
    nf = res["hce_nofriction"]
    assert nf["up"]["bias_n"] > 1.0 and nf["dw"]["bias_n"] < -1.0             # f'_Up high, f'_Dw low
    assert nf["up"]["id2"] > res["hce"]["up"]["id2"] and nf["dw"]["id2"] > res["hce"]["dw"]["id2"]


def test_report_renders_the_thesis_numbers_beside_ours(tmp_path):
    result = V.run_suite(V.SuiteOptions(quick=True, only=("table_5_17",), verbose=False))
    out = V.write_report(result, tmp_path / "validation.md")
    text = out.read_text()
    assert "Table 5.17" in text and "(41.8)" in text and "(42.7)" in text          # thesis test 31, cable 1
    assert "## 10. Runtime" in text
    s = result.sections["table_5_17"]["31"]
    assert s.extra["f_des_max"] >= 50.0 and s.min_true.min() < 20.0               # still slack with f'_min = 50 N


def test_report_generator_types_no_number_or_verdict():
    """docs/validation.md is honest by construction: the text of the report writer holds no number
    (every value comes from a run, a scenario file or thesis_tables.yaml); references to the
    thesis (Eq., Table, Fig., line numbers, sections) and identifiers are not numbers."""
    import ast
    import inspect
    import re

    allowed = re.compile(
        r"Eqs?\. ?[\d.]+(-[\d.]+)?|Tables? [\d.]+(-[\d.]+)?|Figs?\. ?[\d.]+(-[\d.]+)?|\bL\d+(-\d+)?|"
        r"(thesis|sections?) \d+(\.\d+)*|^#+ \d+[a-z]?\.|\bid\d(\.\.id\d)?|EE-\d|\b\d+ picks/min|`[^`]*`|"
        r"chapter \d|\^\d|1/T\b|5b\b")
    tree = ast.parse(inspect.getsource(markdown))
    writers = [f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)
               and (f.name.endswith("_section") or f.name in ("_summary", "write_report", "_cyc", "_cmp"))]
    assert len(writers) >= 12
    bad = []
    for fn in writers:
        for node in ast.walk(fn):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                text = node.value
                if re.fullmatch(r"[\w.+%:-]*", text):        # keys, format specs, identifiers
                    continue
                if re.search(r"\d", allowed.sub("", text)):
                    bad.append(f"{fn.name}:{node.lineno}: {text[:80]!r}")
    assert not bad, "\n".join(bad)
    # and the thesis values it prints come from thesis_tables.yaml
    src = inspect.getsource(markdown._differences_section) + inspect.getsource(markdown._summary)
    assert "thesis_tables" not in src or "th[" in src
