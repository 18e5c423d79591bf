"""The default on claim 1's Minecraft-like sofa with each of its two loop fixes alone.

At b0c4793 six of the default's 20 runs there lost whole episodes (the 7,920-step limit). Two
fixes went in at f6437af: R-MAX in a sub-space re-solves M' when a goal's potential moved
(`RMaxExplorer._goals_moved`), and pi^T coming back to a state has the target model settled
(`SeapotConfig.resolve_loops`). This runs the arm with both, with each alone and with neither
(the first switched off by patching `_goals_moved`, the second by `resolve_loops = 0`), and
prints each one's mean reward per episode, the runs that hit the step limit, and the paired
difference from "both".

    python benchmarks/default_fixes.py [--runs 20]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from seapot import explorers
from seapot.experiments import claims
from seapot.experiments.stats import paired
from seapot.run.one_run import execute

LIMIT = 7920


def arm_runs(runs: int, goals_moved: bool, resolve_loops: int) -> list:
    spec = dataclasses.replace(claims.DEFAULT, params=claims.DEFAULT.params + (("resolve_loops", resolve_loops),))
    jobs = claims.Arm("minecraft", claims.TARGETS["minecraft"], spec).jobs(claims.Options(runs=runs))
    real = explorers.RMaxExplorer._goals_moved
    if not goals_moved:
        explorers.RMaxExplorer._goals_moved = lambda self: False
    try:
        return [execute(job) for job in jobs]
    finally:
        explorers.RMaxExplorer._goals_moved = real


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()
    variants = {"both": (True, 8), "re-solve M' alone": (True, 0), "settle alone": (False, 8), "neither": (False, 0)}
    means = {}
    for name, (goals_moved, loops) in variants.items():
        records = arm_runs(args.runs, goals_moved, loops)
        means[name] = np.array([np.mean(r.rewards) for r in records])
        lost = [i for i, r in enumerate(records) if LIMIT in r.steps]
        line = f"{name:18s} mean {means[name].mean():9.1f} an episode; runs with an episode at the limit: {len(lost)} {lost}"
        if name != "both":
            c = paired(means[name], means["both"])
            line += (f"; minus both {c['mean']:+.1f} [{c['low']:+.1f}, {c['high']:+.1f}], ahead {c['wins']}, "
                     f"behind {c['losses']}, p {c['p']:.2g}")
        print(line, flush=True)


if __name__ == "__main__":
    main()
