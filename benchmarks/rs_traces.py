"""The cost of reward shaping's eligibility traces: RS steps/s with lambda = 0.9 against 0.

The traces are sparse (only pairs whose trace is at least `trace_min`), so their cost per
step should not grow with the state space: the ratio lambda 0.9 / lambda 0 is printed for the
household (8,000 states) and the Minecraft-like house (63,360), each the median of `--repeats`
back-to-back pairs of runs of `--steps` steps. The agents act at random (epsilon 1), so both
take the very same steps and differ only in the learning update.

Run: python benchmarks/rs_traces.py [--steps N] [--repeats R]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.registry import make_agent
from seapot.source import SourceKnowledge


def rate(env_id: str, source, lam: float, steps: int) -> float:
    env = gym.make(env_id)
    driver = Driver(env, make_agent("rs", env, source=source, seed=0, lam=lam, epsilon=1.0), seed=0)
    driver.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        driver.step()
        if driver.done:
            driver.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    for env_id in ("voxelhome/Household-v0", "voxelhome/Minecraft-v0"):
        source = SourceKnowledge.from_model(gym.make(env_id), np.random.default_rng(0))
        rate(env_id, source, 0.9, 1000)  # warm up
        pairs = [(rate(env_id, source, 0.0, args.steps), rate(env_id, source, 0.9, args.steps))
                 for _ in range(args.repeats)]
        one, traced = np.median(pairs, axis=0)
        ratio = np.median([b / a for a, b in pairs])
        print(f"{env_id:24s} RS lambda 0: {one:8,.0f} steps/s, lambda 0.9: {traced:8,.0f} steps/s -> "
              f"ratio {ratio:.2f} (median of {args.repeats})")


if __name__ == "__main__":
    main()
