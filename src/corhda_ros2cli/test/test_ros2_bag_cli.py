"""The fallback `ros2 bag` reaches corhda_bag's verbs (their behaviour is tested in corhda_bag's own
tests; this is the wiring; `corhda bag`'s is corhda_tools' test_bag_cli)."""

from __future__ import annotations

import os

from corhda_ros2cli import ros2_fallback


def test_ros2_bag_runs_corhda_bags_verbs(tmp_path, capsys):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(os.urandom(300))
    assert ros2_fallback.main(["bag", "info", str(junk)]) == 1
    err = capsys.readouterr().err
    assert err.count("not a rosbag2") == 1 and "Traceback" not in err
    assert ros2_fallback.main(["bag", "reindex", str(tmp_path / "none")]) == 1
    err = capsys.readouterr().err
    assert err.count("no such directory") == 1 and "Traceback" not in err
