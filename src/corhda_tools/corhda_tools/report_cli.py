"""`corhda report` (corhda_eval.report; the `bag` verbs are corhda_bag's: corhda_bag.cli)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from corhda_eval.report import add_report_arguments

    r = sub.add_parser("report", help="thesis indices id1..id5, cycle times, plots of a recorded run")
    add_report_arguments(r)
