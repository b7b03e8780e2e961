"""The `corhda` command line: offline tools over the libraries, `--json` for scripts.

Each package contributes its sub-commands through a `register(subparsers)` function in
its own `cli` module; this file only assembles them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys

from corhda_ros.transport import with_transport_profile

SUBCOMMAND_MODULES = (
    "corhda_kinematics.cli",   # ik, fk, plan
    "corhda_fd.cli",           # fd, workspace
    "corhda_hw_sim.cli",       # identify
    "corhda_launch.cli",       # launch
    "corhda_tools.tools_cli",  # info
    "corhda_bag.cli",          # bag
    "corhda_tools.report_cli",  # report
    "corhda_tools.demo",       # demo
    "corhda_tools.validation_cli",  # validate
    "corhda_eval.commission",  # commission
    "corhda_eval.robustness",  # robustness
    "corhda_eval.stop_suite",  # stop-suite
    "corhda_eval.calibrate",  # calibrate
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="corhda", description="CORHDA offline tools (SI units, radians).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # that package's commands are not built yet
        mod.register(sub)
    return parser


def emit(result: dict, as_json: bool) -> None:
    """Print a result dict as JSON (scripts) or as aligned key: value lines (people)."""
    if as_json:
        print(json.dumps(result, indent=2, default=_jsonable))
        return
    for key, value in result.items():
        text = value if isinstance(value, (str, int, float, bool)) else json.dumps(value, default=_jsonable)
        print(f"{key}: {text}")


def _jsonable(obj):  # numpy arrays and scalars
    tolist = getattr(obj, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with_transport_profile(os.environ)      # this process's own participants too (the demo's monitor)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:         # `corhda ... | head`: the reader left; no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
