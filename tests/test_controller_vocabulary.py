"""One vocabulary ([U6] item 3): the controller kinds are corhda_control.params.KINDS everywhere
(node parameter, bringup config, docs, README, message comments) and the controller's timing is
`mode` (lockstep | realtime) as hw_sim's, not a `lockstep` flag."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OLD_KINDS = re.compile(r"\b(hc_e|hc_e_thesis|hc_e_no_friction|hc_f|hc_tau)\b")


def _texts():
    files = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")), *sorted((ROOT / "src").glob("*/README.md")),
             *sorted((ROOT / "src" / "corhda_msgs" / "msg").glob("*.msg")),
             *sorted((ROOT / "src" / "corhda_bringup").rglob("*.yaml")),
             *sorted((ROOT / "src" / "corhda_bringup" / "launch").glob("*.py"))]
    assert len(files) > 10
    for f in files:
        yield f, f.read_text()


def test_docs_readme_and_config_name_no_old_controller_kind():
    from corhda_control.hybrid_controller_node import RENAMED_KINDS

    assert set(RENAMED_KINDS) == {"hc_e", "hc_e_thesis", "hc_e_no_friction", "hc_f", "hc_tau"}
    bad = [f"{f.relative_to(ROOT)}:{i}: {line.strip()}" for f, text in _texts()
           for i, line in enumerate(text.splitlines(), 1) if OLD_KINDS.search(line)]
    assert not bad, "\n".join(bad)


def test_the_bringup_config_and_the_demo_give_the_controller_its_kind_and_mode():
    import yaml

    from corhda_control.params import KINDS
    from corhda_launch.scenario import load_scenario
    from corhda_tools.demo import configure

    cfg = yaml.safe_load((ROOT / "src" / "corhda_bringup" / "config" / "hybrid_controller.yaml").read_text())
    assert cfg["/**"]["ros__parameters"]["controller"] in KINDS
    sc = load_scenario(ROOT / "scenarios" / "demo.yaml")
    for mode in ("lockstep", "realtime"):
        nodes = {n.name: n for n in configure(sc, mode=mode, sched_priority=0).nodes}
        ctl = nodes["hybrid_controller"].parameters
        assert ctl["mode"] == nodes["hw_sim"].parameters["mode"] == mode and "lockstep" not in ctl
    ctl = next(n for n in configure(sc, controller="hcf").nodes if n.name == "hybrid_controller")
    assert ctl.parameters["controller"] == "hcf"
