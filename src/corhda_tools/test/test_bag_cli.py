"""The `corhda bag` and fallback `ros2 bag` commands reach corhda_bag's verbs (their behaviour is
tested in corhda_bag's own tests; this is the wiring of the two CLIs of corhda_tools)."""

from __future__ import annotations

import os

from corhda_tools import cli, ros2_fallback


def test_both_clis_run_corhda_bags_verbs(tmp_path, capsys):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(os.urandom(300))
    assert cli.main(["bag", "info", str(junk)]) == 1
    assert ros2_fallback.main(["bag", "info", str(junk)]) == 1
    err = capsys.readouterr().err
    assert err.count("not a rosbag2") == 2 and "Traceback" not in err
    assert cli.main(["bag", "reindex", str(tmp_path / "none")]) == 1
    assert ros2_fallback.main(["bag", "reindex", str(tmp_path / "none")]) == 1
    err = capsys.readouterr().err
    assert err.count("no such directory") == 2 and "Traceback" not in err


def test_report_is_still_a_corhda_command():
    sub = cli.build_parser()._subparsers._group_actions[0].choices
    assert {"bag", "report"} <= set(sub)
