"""R-MAX learning the target from nothing: the paper's "no transfer" baseline.

It plans and acts over the task's actions only (`seapot.baselines.common.task_actions`, through
R-MAX's action mask), as SEAPoT does: in a navigation task a pick up or put down is always
invalid, and an optimistic learner would otherwise try each in every state.
"""

from __future__ import annotations

import numpy as np

from seapot.adapter import n_actions
from seapot.envs.contract import n_states
from seapot.baselines.common import action_mask
from seapot.rmax import RMaxAgent, RMaxConfig


class NoTransfer:
    """An R-MAX learner over the whole target task, as the driver's Agent."""

    name = "rmax"
    mode = "learn"
    compiled_learning = True  # its episodes may be stepped in compiled code (seapot.run.compiled)

    def __init__(self, n_states: int, n_actions: int, config: RMaxConfig, rng: np.random.Generator,
                 action_mask: np.ndarray | None = None) -> None:
        self.learner = RMaxAgent(n_states, n_actions, config, action_mask=action_mask)
        self.rng = rng

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        pass

    def act(self, state: int) -> int:
        return self.learner.act(state, self.rng)

    def observe(self, state, action, reward, next_state, features, done) -> None:
        self.learner.observe(state, action, reward, next_state, done)


def build(env, source, rng, config: RMaxConfig, bus) -> NoTransfer:
    return NoTransfer(n_states(env), n_actions(env), config, rng, action_mask(env))
