"""SEAPoT and the baselines on the MiniGrid cases (docs/results/minigrid.md's table).

Each case of `seapot.envs.minigrid_cases` (source layout, target layout), exact source
knowledge from the source layout (`SourceKnowledge.from_model`), every method from the same
source with the same seeds; all start at the layout's start pose, so the optimum (the exact
solution of the target, rolled out from there) is one number. Per method: the first episode's
mean return, the mean of the last 10 episodes, and the success rate over all episodes.

    .venv/bin/python benchmarks/minigrid_table.py [--seeds 10] [--episodes 30] [--sensor rays]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from seapot.driver import Driver
from seapot.envs.minigrid_cases import CASES, build_case, optimum
from seapot.registry import make_agent
from seapot.source import SourceKnowledge

METHODS = ("seapot-paper", "seapot", "no_subspace", "model_transfer", "source", "rmax")


def run(case: str, method: str, seeds: int, episodes: int, sensor: str) -> tuple[float, float, float]:
    """(first-episode mean, last-10 mean, success rate) of `method` on `case`."""
    first, last, success = [], [], []
    source_env, _ = build_case(case, sensor=sensor)
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    for seed in range(seeds):
        _, target = build_case(case, sensor=sensor)
        agent = make_agent(method, target, source=source, seed=seed)
        driver = Driver(target, agent, seed=seed)
        results = [driver.run_episode() for _ in range(episodes)]
        first.append(results[0][0])
        last.extend(r for r, _, _ in results[-10:])
        success.extend(s for _, _, s in results)
    return float(np.mean(first)), float(np.mean(last)), float(np.mean(success))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--sensor", default="rays", choices=("distance", "rays", "view"))
    args = parser.parse_args()
    t0 = time.perf_counter()
    print(f"{args.seeds} seeds x {args.episodes} episodes, sensor {args.sensor!r}; "
          "each cell: first episode, last 10, success rate")
    print("| case | source optimum | optimum | " + " | ".join(METHODS) + " |")
    print("|---|---|---|" + "---|" * len(METHODS))
    for case in CASES:
        source_env, target = build_case(case, sensor=args.sensor)
        cells = []
        for method in METHODS:
            f, l10, s = run(case, method, args.seeds, args.episodes, args.sensor)
            cells.append(f"{f:.1f}, {l10:.1f}, {s:.2f}")
        print(f"| {case} | {optimum(source_env):.0f} | {optimum(target):.0f} | " + " | ".join(cells) + " |",
              flush=True)
    print(f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
