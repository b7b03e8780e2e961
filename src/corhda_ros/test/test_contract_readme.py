"""src/corhda_msgs/README.md's topic table is the contract of corhda_ros.ros_contract (QoS per topic)."""

from __future__ import annotations

import re
from pathlib import Path

from corhda_ros import ros_contract as rc

README = Path(__file__).resolve().parents[2] / "corhda_msgs" / "README.md"


def _rows() -> dict[str, tuple[str, str]]:
    rows = {}
    for line in README.read_text().splitlines():
        m = re.match(r"\|\s*`([^`]+)`\s*\|\s*([^|]+?)\s*\|\s*([^|]+?)\s*\|", line)
        if m and m.group(1).startswith("/"):
            rows[m.group(1)] = (m.group(2), m.group(3))
    return rows


def test_every_table_row_states_the_contracts_qos():
    rows = _rows()
    specs = {s.name: s for s in vars(rc).values() if isinstance(s, rc.TopicSpec)}
    assert len(rows) >= 12, rows
    for topic, (type_name, qos) in rows.items():
        spec = specs.get(topic)
        assert spec is not None, f"{topic}: in the README, not in ros_contract"
        assert type_name == spec.type_name.replace("/msg/", "/"), (topic, type_name, spec.type_name)
        assert ("reliable" if spec.reliable else "best effort") in qos, (topic, qos)
        assert ("transient local" in qos) == spec.transient_local, (topic, qos)
        assert ("KEEP_ALL" in qos) if spec.keep_all else (f"depth {spec.depth}" in qos), (topic, qos, spec.depth)
        m = re.search(r"publishers (\d+)", qos)
        assert (int(m.group(1)) if m else None) == spec.writer_depth, (topic, qos, spec.writer_depth)


def test_a_publishers_history_is_writer_depth_deep():
    from corhda_ros.ros_qos import qos_for

    assert qos_for(rc.DRIVE_STATE, writer=True).depth == 1000
    assert qos_for(rc.DRIVE_STATE).depth == rc.DRIVE_STATE.depth
    assert qos_for(rc.PLAN, writer=True).depth == rc.PLAN.depth


def test_the_bags_doc_states_the_publishers_history():
    doc = (Path(__file__).resolve().parents[3] / "docs" / "bags_and_reports.md").read_text()
    d = rc.DRIVE_STATE.writer_depth
    assert rc.GROUND_TRUTH.writer_depth == rc.CONTROLLER_STATUS.writer_depth == rc.DRIVE_RECORD.writer_depth == d
    # 1 kHz for the drive pair, 100 Hz for the batches
    assert f"{d}-message history" in doc and f"up to {d // 1000} s (drive pair) or {d // 100} s" in doc
