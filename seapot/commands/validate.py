"""`seapot validate FILE...`: check scenario files without running them.

Each file is read and validated completely (worlds built, edits and scripted events simulated);
one line per file says it is fine or what is wrong (user strings with control characters
escaped, an error cut to one line of bounded length). Exit status 0 when all are valid, 2 if not.
"""

from __future__ import annotations

import argparse
import sys

NAME = "validate"
HELP = "check scenario files without running them"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="scenario files (.toml)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a value before checking (as for seapot run)")


def run(args: argparse.Namespace) -> int:
    from seapot.exceptions import SeapotError
    from seapot.scenario import load_scenario
    from seapot.scenario.limits import one_line, terminal_safe
    from voxelhome.errors import VoxelHomeError

    bad = 0
    for path in args.files:
        try:
            scenario = load_scenario(path, args.overrides)
        except (SeapotError, VoxelHomeError) as exc:  # ScenarioError, or anything else a user caused
            bad += 1
            print(one_line(f"error: {exc}"), file=sys.stderr)
            continue
        print(terminal_safe(f"ok: {path}: {scenario.title} ({scenario.summary()})"))
        for w in scenario.warnings:
            print(one_line(f"  warning: {w}"))
    if len(args.files) > 1:
        print(f"{len(args.files) - bad} of {len(args.files)} file(s) valid", file=sys.stderr if bad else sys.stdout)
    return 2 if bad else 0
