"""The `corhda bag` command reaches corhda_bag's verbs (their behaviour is tested in corhda_bag's own
tests; this is the wiring of the `corhda` CLI; the fallback `ros2 bag`'s is corhda_ros2cli's test)."""

from __future__ import annotations

import os

from corhda_tools import cli


def test_corhda_bag_runs_corhda_bags_verbs(tmp_path, capsys):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(os.urandom(300))
    assert cli.main(["bag", "info", str(junk)]) == 1
    err = capsys.readouterr().err
    assert err.count("not a rosbag2") == 1 and "Traceback" not in err
    assert cli.main(["bag", "reindex", str(tmp_path / "none")]) == 1
    err = capsys.readouterr().err
    assert err.count("no such directory") == 1 and "Traceback" not in err


def test_report_is_still_a_corhda_command():
    sub = cli.build_parser()._subparsers._group_actions[0].choices
    assert {"bag", "report"} <= set(sub)
