"""Fixtures the corhda_eval tests share."""

from __future__ import annotations

import argparse
import copy

import pytest


@pytest.fixture(scope="module")
def cfg():
    """The robustness configuration with a short benchmark (one 0.6 s cycle per run)."""
    from corhda_eval import population

    c = copy.deepcopy(population.load_config())
    c["scenarios"]["benchmark"]["cycles"] = 1
    return c


@pytest.fixture
def corhda():
    """`corhda ARGV...` for the sub-commands corhda_eval's modules register (commission, robustness,
    stop-suite, calibrate, report), through a parser built as the CLI builds it; the `corhda` entry point
    that assembles them is corhda_tools' (corhda_tools.cli), which depends on this package, never the
    other way."""
    from corhda_eval import calibrate, commission, robustness, stop_suite
    from corhda_eval.report import add_report_arguments

    def main(argv: list[str]) -> int:
        parser = argparse.ArgumentParser(prog="corhda")
        sub = parser.add_subparsers(dest="command", required=True)
        for mod in (commission, robustness, stop_suite, calibrate):
            mod.register(sub)
        add_report_arguments(sub.add_parser("report"))
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)

    return main
