"""Dyna-Q (Sutton 1990; Sutton and Barto, section 8.2): Q-learning plus planning from a model.

Every real step updates Q by Q-learning and records the transition in a learned model; then
`planning_steps` simulated updates each pick a previously observed (s, a) at random, draw an
outcome from the model and apply the same Q-learning update. The textbook's tabular Dyna-Q
keeps only the last outcome of each pair (it assumes a deterministic world); these worlds
slip 20% of the time, so the model here keeps outcome counts (`seapot.model.TabularModel`)
and samples an outcome in proportion, with its mean reward: the same algorithm with a sample
model that is right for stochastic dynamics.

Defaults are the textbook's Dyna maze settings: alpha = 0.1, gamma = 0.95, epsilon = 0.1,
and its largest planning budget, n = 50 updates per real step, with one change: Q starts at
r_step / (1 - gamma) (`seapot.baselines.common.initial_value`, -20 here), not 0. The maze pays
0 a step, where 0 is that same rule; under -1 a step, 0 is optimistic and sends the learner
through every invalid action in every state. Only the task's actions are taken (and counted
in the planning backups' max). The planning loop is a numba kernel: 50 updates cost a few
microseconds, less than the environment step.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numba
import numpy as np

from seapot.adapter import n_actions
from seapot.envs.contract import n_states
from seapot.baselines.common import initial_value, task_actions
from seapot.baselines.qtable import QTable
from seapot.exceptions import ConfigError
from seapot.model import TabularModel


@dataclass(frozen=True)
class DynaQConfig:
    """Dyna-Q's parameters.

    Attributes:
        alpha: step size (real and simulated updates).
        gamma: discount.
        epsilon: exploration rate of the epsilon-greedy behaviour.
        planning_steps: simulated updates per real step (n).
        q0: initial Q value; None: r_step / (1 - gamma) (`common.initial_value`).
    """

    alpha: float = 0.1
    gamma: float = 0.95
    epsilon: float = 0.1
    planning_steps: int = 50
    q0: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha <= 1.0 or not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"dyna-q: need 0 < alpha <= 1 and 0 <= gamma < 1, got {self.alpha}, {self.gamma}")
        if not 0.0 <= self.epsilon <= 1.0 or self.planning_steps < 0:
            raise ConfigError(f"dyna-q: need 0 <= epsilon <= 1 and planning_steps >= 0, "
                              f"got {self.epsilon}, {self.planning_steps}")


class DynaQAgent:
    """Tabular Dyna-Q with a sample model.

    Args:
        n_states, n_actions: the target task's sizes.
        config: parameters, with `q0` given (`build` applies the rule).
        rng: all of the agent's randomness.
        actions: the task's actions (default: all).
    """

    name = "dyna-q"
    mode = "learn"
    compiled_learning = True  # its episodes may be stepped in compiled code (seapot.run.compiled)

    def __init__(self, n_states: int, n_actions: int, config: DynaQConfig, rng: np.random.Generator,
                 actions: np.ndarray | None = None) -> None:
        if config.q0 is None:
            raise ConfigError("dyna-q: the agent needs q0; build() derives it from the task")
        self.config, self.rng = config, rng
        self.table = QTable(n_states, n_actions, config.alpha, config.gamma, config.q0, actions)
        self.model = TabularModel(n_states, n_actions, capacity=3)
        self.pairs = np.zeros(1024, np.int64)  # observed pairs s * A + a, in order first seen
        self.n_pairs = 0

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        pass

    def act(self, state: int) -> int:
        return self.table.epsilon_greedy(state, self.config.epsilon, self.rng)

    def observe(self, state, action, reward, next_state, features, done) -> None:
        self.table.update(state, action, reward, next_state, done)
        self.model_step(state, action, reward, next_state, done)

    def model_step(self, state, action, reward, next_state, done) -> None:
        """What a real step does after its Q-learning update: count it, then plan (also where
        `seapot.run.compiled` hands a step back to Python for the model to widen)."""
        m = self.model
        if m.total[state, action] == 0:
            if self.n_pairs == self.pairs.size:
                self.pairs = np.concatenate([self.pairs, np.zeros_like(self.pairs)])
            self.pairs[self.n_pairs] = state * m.n_actions + action
            self.n_pairs += 1
        m.update(state, action, reward, next_state, done)
        n = self.config.planning_steps
        if n:
            _plan(self.table.q, m.succ, m.done, m.count, m.reward_sum, m.total, m.n_slots,
                  self.pairs, self.n_pairs, self.rng.random(2 * n), self.config.alpha, self.config.gamma)

    def greedy_policy(self) -> np.ndarray:
        return self.table.policy()


@numba.njit(cache=True)
def _plan(q, succ, done, count, reward_sum, total, n_slots, pairs, n_pairs, uniforms, alpha, gamma):
    """len(uniforms) / 2 simulated Q-learning updates on model samples."""
    n_actions = q.shape[1]
    for i in range(uniforms.shape[0] // 2):
        p = pairs[min(int(uniforms[2 * i] * n_pairs), n_pairs - 1)]
        s, a = p // n_actions, p % n_actions
        u = uniforms[2 * i + 1] * total[s, a]
        k = 0
        acc = count[s, a, 0]
        while acc <= u and k < n_slots[s, a] - 1:
            k += 1
            acc += count[s, a, k]
        r = reward_sum[s, a, k] / count[s, a, k]
        target = r
        if not done[s, a, k]:
            s2 = succ[s, a, k]
            best = q[s2, 0]
            for b in range(1, n_actions):
                if q[s2, b] > best:
                    best = q[s2, b]
            target += gamma * best
        q[s, a] += alpha * (target - q[s, a])


def build(env, source, rng, config: DynaQConfig, bus) -> DynaQAgent:
    """Dyna-Q on the env's task actions, Q0 by its rule unless given."""
    q0 = config.q0 if config.q0 is not None else initial_value(env, config.gamma)
    return DynaQAgent(n_states(env), n_actions(env), dataclasses.replace(config, q0=q0), rng, task_actions(env))
