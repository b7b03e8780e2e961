"""`corhda launch`: start a scenario's node graph (registered into the `corhda` entry point, corhda_tools.cli)."""

from __future__ import annotations

import argparse
import sys


def _launch(args: argparse.Namespace) -> int:
    from .launcher import run_scenario
    from .scenario import ScenarioError, load_scenario

    try:
        sc = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"corhda launch: {exc}", file=sys.stderr)
        return 2
    return run_scenario(sc, domain_id=args.domain, duration_s=args.duration,
                        composed=True if args.composed else None, namespace=args.namespace)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("launch", help="start a scenario's node graph and supervise it until Ctrl-C")
    p.add_argument("scenario", help="scenario YAML (e.g. scenarios/demo.yaml)")
    p.add_argument("--composed", action="store_true", help="all nodes in one process")
    p.add_argument("--domain", type=int, help="ROS_DOMAIN_ID (default: the environment's)")
    p.add_argument("--duration", type=float, help="stop after this many wall seconds")
    p.add_argument("--namespace", help="namespace of every node and its topics (default: the scenario's, corhda)")
    p.set_defaults(handler=_launch)
