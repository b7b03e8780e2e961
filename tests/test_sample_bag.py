"""The committed sample bag (bags/sample_cycle): readable, reportable, and replayable through the graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from corhda_bag.bag import info, read_messages
from corhda_eval.report import write_report
from corhda_launch.scenario import load_scenario
from corhda_tools.demo import configure, run_demo

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "bags" / "sample_cycle"


def _plans(bag: Path) -> list:
    return [m for _t, _ns, m in read_messages(bag, ["/corhda/plan"])]


def test_sample_bag_info_and_report(tmp_path):
    bi = info(SAMPLE)
    counts = {t.name: t.count for t in bi.topics}
    assert bi.storage == "mcap" and bi.version == 9
    assert counts["/corhda/pick_poses"] == 1 and counts["/corhda/plan"] == 1
    assert counts["/corhda/drive/state"] > 1000 and counts["/corhda/sim/load_cells"] > 100
    rep = write_report(SAMPLE, tmp_path / "report", plots=False)
    s = rep.summary
    # batched load cells: every 1 ms sample of the recording is there (10 per message, the last one
    # flushed partial when hw_sim stopped)
    n_lc = counts["/corhda/sim/load_cells"]
    assert 10 * (n_lc - 1) < s["tensions"]["windows"]["all"]["n_samples"] <= 10 * n_lc
    assert s["cycles"]["done"] == 1
    per_cable = s["tensions"]["windows"]["executing"]["per_cable"]
    assert min(c["min_tension_n"] for c in per_cable) >= s["tensions"]["f_min_n"]


@pytest.mark.ros
@pytest.mark.slow
def test_sample_bag_replays_through_the_graph(tmp_path):
    """Play the recorded pick pose into a fresh graph: the same plan is made and executed."""
    sc = configure(load_scenario(ROOT / "scenarios" / "demo.yaml"), cycle_time_s=1.0)
    res = run_demo(sc, tmp_path / "replay", timeout_s=240, progress=False, report=False, replay_picks=SAMPLE)
    assert (res.done, res.rejected, res.aborted) == (1, 0, 0)
    recorded, replayed = _plans(SAMPLE), _plans(tmp_path / "replay")
    assert len(replayed) == 1
    np.testing.assert_allclose(replayed[0].pose, recorded[0].pose, atol=1e-12)
    np.testing.assert_allclose(replayed[0].cable_length_m, recorded[0].cable_length_m, atol=1e-12)
