"""The `corhda` CLI assembles corhda_eval's commands (their behaviour is tested in corhda_eval's own
tests; this is the wiring), and `corhda validate` (corhda_tools.validation_cli) refuses bad input with
exit code 2 and the reason."""

from __future__ import annotations

import pytest

from corhda_tools import cli


def test_the_evaluation_commands_are_corhda_commands():
    sub = cli.build_parser()._subparsers._group_actions[0].choices
    assert {"report", "validate", "commission", "robustness", "stop-suite", "calibrate"} <= set(sub)


def test_validate_rejects_bad_input(capsys):
    assert cli.main(["validate", "--only", "paths", "--controllers", "hce,nonsense", "--silent",
                     "--out", "/nonexistent/x.md"]) == 2
    assert "nonsense" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["validate", "--only", "everything"])
