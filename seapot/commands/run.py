"""`seapot run FILE.toml`: run a scenario headless, print a summary, check its expectations.

Exit status: 0 when every [expect] check holds, 1 when one fails (each failure is named with
its measured value), 2 for a file or option that cannot be used.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

NAME = "run"
HELP = "run a scenario file headless: progress, summary table, events.jsonl and results.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="FILE.toml", help="the scenario file (see docs/scenarios.md)")
    parser.add_argument("--quick", action="store_true",
                        help="the file's [run.quick] settings (default 1 run of at most 5 episodes)")
    parser.add_argument("--seed", type=int, default=None, help="override agent.seed")
    parser.add_argument("--out", default=None, help="output folder (default runs/<scenario name>/)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a value of the file, e.g. --set agent.n=4 --set run.episodes=20 "
                             "(repeatable; values in TOML syntax)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-events", action="store_true",
                        help="do not write events.jsonl (the file's [run] events = false does the same; "
                             "otherwise it stops at [run] events_max_mb, default 50 MB)")


def run(args: argparse.Namespace) -> int:
    from seapot.exceptions import ConfigError
    from seapot.scenario import load_scenario
    from seapot.scenario.limits import one_line, terminal_safe
    from seapot.run.headless import run_scenario

    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append(f"agent.seed={args.seed}")
    scenario = load_scenario(args.scenario, overrides)
    settings = scenario.settings(args.quick)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").touch()
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot write there ({exc.strerror})") from None
    for w in scenario.warnings:
        print(one_line(f"warning: {w}"), file=sys.stderr)
    methods = ", ".join(f"{m} ({eps} ep.)" for m, eps in scenario.methods(args.quick))
    print(terminal_safe(f"{scenario.name}: {settings.runs} run(s) of {methods}{' [quick]' if args.quick else ''}"),
          flush=True)
    t0 = time.perf_counter()
    events = False if args.no_events else None
    result = run_scenario(scenario, quick=args.quick, out_dir=out, progress=not args.no_progress, events=events,
                          on_truncated=lambda line: print(f"note: {line}", file=sys.stderr, flush=True))
    print(result.summary())
    wrote = "events.jsonl, results.json, summary.txt" if result.events is not None else "results.json, summary.txt"
    print(terminal_safe(f"wrote {out}/{wrote} ({time.perf_counter() - t0:.1f} s)"))
    failed = [c for c in result.checks if not c.ok]
    if failed:
        print(f"{len(failed)} of {len(result.checks)} check(s) failed", file=sys.stderr)
        return 1
    return 0
