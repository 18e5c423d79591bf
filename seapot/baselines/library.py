"""A library of solved source tasks and how their policies score on each other's tasks.

Bayesian policy reuse needs, for every library task tau and library policy pi, the
distribution of the performance signal an episode of pi in tau gives (its observation model
P(U | tau, pi)). The signal here is the episode's total reward, as in Rosman et al.'s
experiments, and its distribution is computed exactly rather than sampled: for a fixed policy
the return over at most H steps has a mean and a second moment that follow the same backward
recursion as policy evaluation, from the task's true model and its start distribution
(voxelhome draws a random start cell, heading and task variables on every reset). The
Gaussian with those two moments is the observation model.

The exact evaluation itself is `seapot.policy_evaluation` (running scores final policies with
it too).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from seapot.envs.contract import contract
from seapot.exceptions import ConfigError
from seapot.mdp import solve
from seapot.policy_evaluation import return_moments, start_distribution


@dataclass(frozen=True)
class PolicyLibrary:
    """Solved source tasks, their optimal policies, and the observation model.

    Attributes:
        names: (L,) task names.
        policies: int64 (L, S) the optimal policy of each library task.
        mean: (L, L) mean[t, p] = expected return of policy p in task t.
        std: (L, L) its standard deviation.
        horizon: the episode step limit the returns were computed for.
    """

    names: tuple[str, ...]
    policies: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    horizon: int
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def size(self) -> int:
        return len(self.names)

    @classmethod
    def build(cls, tasks: Sequence[tuple[str, Any]], horizon: int, gamma: float = 0.95,
              start_samples: int = 4096) -> PolicyLibrary:
        """Solve each task exactly and score every policy on every task.

        Args:
            tasks: (name, env) pairs: the library's tasks, each an env whose world is that
                task (its `transition_table()` is the true model). The envs are reset.
            horizon: the episode step limit of the returns.
            gamma: discount of the exact solves.
            start_samples: resets used to estimate each task's start distribution.

        Raises:
            ConfigError: no tasks, or tasks of different sizes.
        """
        if not tasks:
            raise ConfigError("a policy library needs at least one task")
        mdps = [contract(env).model() for _, env in tasks]
        if len({m.next_state.shape[:2] for m in mdps}) != 1:
            raise ConfigError("library tasks must share one state-action space")
        policies = np.stack([solve(m, gamma=gamma).policy for m in mdps]).astype(np.int64)
        starts = [start_distribution(env, start_samples) for _, env in tasks]
        n = len(tasks)
        mean, std = np.zeros((n, n)), np.zeros((n, n))
        for t in range(n):
            for p in range(n):
                mean[t, p], std[t, p] = return_moments(mdps[t], policies[p], starts[t], horizon)
        return cls(tuple(name for name, _ in tasks), policies, mean, std, int(horizon))


def variant_env(env: Any, cells: Sequence[tuple[int, int]], block: str = "obstacle") -> Any:
    """A new voxelhome env like `env` (same task, slip, sensor, horizon) with `block` placed
    on each of `cells` of a copy of its current world.

    Raises:
        ConfigError: `env` is not a voxelhome env.
    """
    base = env.unwrapped
    if not hasattr(base, "world") or not hasattr(base, "task"):
        raise ConfigError(f"{base!r} is not a voxelhome env; library variants edit a voxelhome world")
    world = base.world.copy()
    for x, y in cells:
        world.place(int(x), int(y), block)
    return type(base)(house=world, task=base.task, slip=base.slip, sensor_noise=base.sensor_noise,
                      sensor_range=base.sensor_range, max_steps=base.max_steps, start=base.start,
                      view_size=base.view_size)


def busiest_cells(env: Any, policy: np.ndarray, start: np.ndarray, steps: int = 200) -> list[tuple[int, int]]:
    """Free, non-landmark cells ordered by how often `policy` passes them, busiest first.

    Visits are the expected state occupancy of the policy over `steps` steps from `start`
    in the env's current world; only cells whose blocking keeps every free cell reachable
    from every other are listed (furniture moved, not a room walled off).
    """
    base = env.unwrapped
    mdp = contract(env).model()
    s_idx = np.arange(mdp.n_states)
    nxt, cont = mdp.next_state[s_idx, policy], mdp.continuation()[s_idx, policy]
    occ, d = np.zeros(mdp.n_states), np.asarray(start, dtype=np.float64).copy()
    for _ in range(steps):
        occ += d
        d = np.bincount(nxt.ravel(), weights=(d[:, None] * cont).ravel(), minlength=mdp.n_states)
    cells = base.state_cells(s_idx)
    W = base.world.width
    per_cell = np.bincount(cells[:, 1] * W + cells[:, 0], weights=occ, minlength=base.world.n_cells)
    landmarks = {tuple(v) for v in base.world.landmarks.values()}
    blocked = base.world.blocked
    out = []
    for c in np.argsort(-per_cell, kind="stable"):
        x, y = int(c % W), int(c // W)
        if per_cell[c] <= 0 or blocked[x, y] or (x, y) in landmarks:
            continue
        trial = blocked.copy()
        trial[x, y] = True
        if _connected(~trial):
            out.append((x, y))
    return out


def _connected(free: np.ndarray) -> bool:
    """Whether the free cells of a (W, D) grid form one 4-connected region."""
    cells = np.argwhere(free)
    if len(cells) == 0:
        return True
    seen = np.zeros_like(free)
    stack = [tuple(cells[0])]
    seen[stack[0]] = True
    n = 1
    while stack:
        x, y = stack.pop()
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            u, v = x + dx, y + dy
            if 0 <= u < free.shape[0] and 0 <= v < free.shape[1] and free[u, v] and not seen[u, v]:
                seen[u, v] = True
                n += 1
                stack.append((u, v))
    return n == len(cells)


def library_around(env: Any, size: int, horizon: int | None = None) -> PolicyLibrary:
    """A library of the env's current world and `size - 1` variants, each with one busy cell
    of its optimal policy blocked (the busiest first): a default when none is given."""
    horizon = int(horizon or contract(env).max_steps)
    mdp = contract(env).model()
    policy = solve(mdp).policy
    base = variant_env(env, [])
    cells = busiest_cells(base, policy, start_distribution(base, 1024))[: max(size - 1, 0)]
    tasks = [("source", base)] + [(f"blocked {x},{y}", variant_env(env, [(x, y)])) for x, y in cells]
    return PolicyLibrary.build(tasks, horizon)
