"""A source model from a simulator: put the env in each state, step each action, write it down.

For envs with no tabular model but a way to be put in a state (`restore(state)`, as
`seapot.envs.minigrid.MiniGridAdapter` has): every action is stepped once from every standable
state, so the dynamics must be deterministic (an env with noise in its moves needs a model or
R-MAX). The env is reset before and after, so it is left as a fresh episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def model_by_stepping(c: Any, seed: int | None = None):
    """The `TabularMDP` of the contract `c`'s env, stepped from every standable state.

    Rows of states that are not standable (walls, lava, the goal) stay empty: the agent never
    acts there, and the target model treats them as new ground.
    """
    from seapot.mdp import TabularMDP

    env, adapter = c.env, c.adapter()
    restore = c._get("restore")
    S, A = c.n_states, c.n_actions
    P: dict[int, dict[int, list]] = {s: {a: [] for a in range(A)} for s in range(S)}
    env.reset(seed=seed)
    for s in np.flatnonzero(c.standable()):
        for a in range(A):
            restore(int(s))
            obs, r, terminated, _, info = env.step(a)
            P[int(s)][a] = [(1.0, adapter.state(obs, info), float(r), bool(terminated))]
    env.reset(seed=seed)
    return TabularMDP.from_gymnasium_P(P, S, A)
