"""`seapot demo`: a headless run that tells, step by step, how SEAPoT adapts to a changed home.

The agent knows the household (its source task, solved exactly); a bench is then put across
the study's walkway. The demo prints each episode, and for the first encounters each change
detected, the sub-space extracted, the exploration and the local policy composed, then
compares the rewards with R-MAX learning the changed home from nothing.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.events import EventBus
from seapot.registry import make_agent
from seapot.source import SourceKnowledge

NAME = "demo"
HELP = "run a short headless SEAPoT episode series and explain what happens"
HEADINGS = "NESW"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", default="voxelhome/HouseholdNav-v0", help="a voxelhome env id")
    parser.add_argument("--block", default="6,8;7,8;8,8",
                        help="cells to block in the target, 'x,y;x,y' (default: across the study)")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--explain", type=int, default=3, help="episodes to narrate in detail")


def _cells(text: str) -> list[tuple[int, int]]:
    from seapot.exceptions import ConfigError

    try:
        return [tuple(int(v) for v in part.split(",")) for part in text.split(";") if part.strip()]
    except ValueError:
        raise ConfigError(f"--block must look like 'x,y;x,y', got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    source_env = gym.make(args.env)
    base = source_env.unwrapped
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(args.seed))
    cells = _cells(args.block)

    def where(state: int) -> str:
        x, y, heading = base.pose(state)
        return f"({x},{y}) facing {heading.name[0]}"

    print(f"{args.env}: {base.n_states:,} states. The source task is solved on the unchanged home.")
    print(f"The target home has obstacles at {cells}.\n")
    totals = {}
    for method, narrate in (("seapot", True), ("rmax", False)):
        env = gym.make(args.env)
        for x, y in cells:
            env.unwrapped.world.place(x, y)
        bus = EventBus()
        if narrate:
            bus.subscribe(lambda e: _narrate(e, where) if e.episode < args.explain else None)
        agent = make_agent(method, env, source=source, seed=args.seed, bus=bus)
        driver = Driver(env, agent, bus=bus, seed=args.seed)
        rewards = []
        print(f"== {method} ==")
        for i in range(args.episodes):
            total, steps, done = driver.run_episode()
            rewards.append(total)
            print(f"episode {i}: reward {total:+.0f} in {steps} steps{'' if done else ' (time limit)'}")
        totals[method] = rewards
        print()
    s, r = totals["seapot"], totals["rmax"]
    print(f"jump start (first episode): SEAPoT {s[0]:+.0f} vs no transfer {r[0]:+.0f}")
    print(f"mean reward over {args.episodes} episodes: SEAPoT {np.mean(s):+.1f} vs no transfer {np.mean(r):+.1f}")
    return 0


def _narrate(event, where) -> None:
    indent = "  " if event.kind == "change_detected" else "    "
    if event.kind in ("change_detected", "subspace_extracted", "local_policy_solved", "policy_composed"):
        prefix = f"step {event.step}: " if event.kind == "change_detected" else ""
        print(f"{indent}{prefix}{event.describe(where)}")