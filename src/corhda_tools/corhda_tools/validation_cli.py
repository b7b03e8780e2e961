"""`corhda validate`: the thesis chapter-5 validation suite (corhda_eval.validation).

    corhda validate [--quick] [--only SECTION ...] [--controllers hce,ikc,...]
                    [--out docs/validation.md] [--plots DIR] [--save-results FILE] [--from-results FILE]

Runs the scenarios of scenarios/validation/ in process (lockstep plant + controller), writes
the report with the thesis numbers beside ours and the PNGs. ``--from-results`` re-renders a
report from a saved run without simulating. Exit code 0 when done, 2 on bad input.
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path


def _controllers(text: str) -> tuple[str, ...]:
    out = tuple(c.strip() for c in text.split(",") if c.strip())
    if not out:
        raise argparse.ArgumentTypeError("expected a comma-separated list of controller kinds")
    return out


def _validate(args: argparse.Namespace) -> int:
    from corhda_eval.validation import (
        DEFAULT_CONTROLLERS,
        SECTIONS,
        Log,
        SuiteOptions,
        ValidationError,
        run_suite,
        write_report,
    )

    try:
        if args.from_results:
            with open(args.from_results, "rb") as fh:
                result = pickle.load(fh)
        else:
            only = tuple(args.only) if args.only else SECTIONS
            opts = SuiteOptions(quick=args.quick, only=only,
                                controllers=args.controllers or DEFAULT_CONTROLLERS,
                                scenario_dir=Path(args.scenarios) if args.scenarios else None,
                                verbose=not args.silent)
            result = run_suite(opts, Log(verbose=not args.silent))
            if args.save_results:
                Path(args.save_results).parent.mkdir(parents=True, exist_ok=True)
                with open(args.save_results, "wb") as fh:
                    pickle.dump(result, fh)
    except (ValidationError, OSError, pickle.UnpicklingError) as exc:
        print(f"corhda validate: {exc}", file=sys.stderr)
        return 2
    out = write_report(result, Path(args.out), Path(args.plots) if args.plots else None)
    print(f"corhda validate: wrote {out} ({result.wall_s:.0f} s of runs)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from corhda_eval.validation import SECTIONS

    p = sub.add_parser("validate", help="run the thesis chapter-5 validation suite and write docs/validation.md")
    p.add_argument("--quick", action="store_true", help="a short subset (about a minute)")
    p.add_argument("--only", nargs="+", choices=SECTIONS, metavar="SECTION",
                   help=f"run only these sections: {', '.join(SECTIONS)}")
    p.add_argument("--controllers", type=_controllers, default=None,
                   help="controller kinds of the paths section, comma-separated "
                        "(default hce,ikc,hce_nofriction,hcf,hctau)")
    p.add_argument("--out", default="docs/validation.md", help="report path (default docs/validation.md)")
    p.add_argument("--plots", default=None, help="PNG directory (default: validation/ next to the report)")
    p.add_argument("--scenarios", default=None, help="scenario directory (default: the repo's scenarios/validation)")
    p.add_argument("--save-results", default=None, help="pickle the results here (to re-render later)")
    p.add_argument("--from-results", default=None, help="re-render the report from saved results, no simulation")
    p.add_argument("--silent", action="store_true", help="no progress lines on stderr")
    p.set_defaults(handler=_validate, func=_validate)
