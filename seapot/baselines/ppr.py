"""Probabilistic policy reuse (Fernandez and Veloso 2006): PRQ-learning with pi-reuse.

A Q-learner for the target task that reuses past policies as a probabilistic bias. Each
episode it picks one policy of {the past policies, its own new policy} by a softmax over their
average reuse gains W (temperature tau, raised by delta_tau every episode). With its own
policy it runs an epsilon-greedy Q-learning episode; with a past policy it runs pi-reuse: at
step h of the episode it follows the past policy with probability psi_h and acts
epsilon-greedily on its own Q otherwise, psi_1 = psi and psi_{h+1} = psi_h * upsilon. Q is
updated on every step either way, and the episode's discounted return updates the chosen
policy's W. The library here is the source policy (the paper's single-source setting), so
the choice is between reusing it and learning alone.

Defaults follow the paper's grid-world experiments (psi = 1, upsilon = 0.95, tau starts at 0
and grows by 0.05 per episode, gamma = 0.95, alpha = 0.05, Q starting at 0) with one
documented change: the paper's epsilon-greedy is an exploitation probability that starts at
0 and grows by 0.0005 per episode, tuned for thousands of episodes; over the 100 episodes of
these experiments it would stay near-random, so here epsilon is a constant exploration rate,
10% by default (the rate the SEAPoT paper uses for epsilon-greedy exploration).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seapot.adapter import n_actions, n_states
from seapot.baselines.qtable import QTable
from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class PPRConfig:
    """PRQ-learning's parameters.

    Attributes:
        psi: probability of following the past policy at the first step of a reuse episode.
        upsilon: decay of psi per step within an episode.
        alpha: Q-learning step size.
        gamma: discount (of Q-learning and of the reuse gain W).
        epsilon: exploration rate of the epsilon-greedy choices on the new policy.
        tau0: initial softmax temperature of the policy choice.
        delta_tau: temperature increase per episode.
        selection: "prq" (softmax over reuse gains, the PRQ-learning algorithm) or "reuse"
            (every episode is a pi-reuse episode of the source policy, the pi-reuse
            strategy on its own).
        q0: initial Q value.
    """

    psi: float = 1.0
    upsilon: float = 0.95
    alpha: float = 0.05
    gamma: float = 0.95
    epsilon: float = 0.1
    tau0: float = 0.0
    delta_tau: float = 0.05
    selection: str = "prq"
    q0: float = 0.0

    def __post_init__(self) -> None:
        for name in ("psi", "upsilon", "epsilon"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"ppr: {name} must be in [0, 1], got {getattr(self, name)}")
        if not 0.0 < self.alpha <= 1.0 or not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"ppr: need 0 < alpha <= 1 and 0 <= gamma < 1, got {self.alpha}, {self.gamma}")
        if self.selection not in ("prq", "reuse"):
            raise ConfigError(f"ppr: selection must be 'prq' or 'reuse', got {self.selection!r}")


class PPRAgent:
    """PRQ-learning over a library of past policies plus the new one (the last index).

    Args:
        n_states, n_actions: the target task's sizes.
        library: (L, S) past policies (here: the source policy).
        config: parameters.
        rng: all of the agent's randomness.
    """

    name = "ppr"

    def __init__(self, n_states: int, n_actions: int, library: np.ndarray, config: PPRConfig,
                 rng: np.random.Generator) -> None:
        self.config, self.rng = config, rng
        self.library = np.atleast_2d(np.asarray(library, dtype=np.int64))
        self.table = QTable(n_states, n_actions, config.alpha, config.gamma, config.q0)
        n = self.library.shape[0] + 1  # the past policies, then the new one
        self.gain = np.zeros(n)  # W: average discounted return of episodes that used each
        self.uses = np.zeros(n, np.int64)
        self.tau = config.tau0
        self.chosen = -1
        self.psi = config.psi
        self.h = 0
        self.ret = 0.0
        self._mode = "learn"
        self._started = False

    @property
    def mode(self) -> str:
        return self._mode

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        if self._started:
            self._close_episode()
        self._started = True
        self.chosen = self._choose()
        self.psi, self.h, self.ret = self.config.psi, 0, 0.0

    def act(self, state: int) -> int:
        if self.chosen < self.library.shape[0] and self.rng.random() < self.psi:
            self._mode = "source"
            return int(self.library[self.chosen, state])
        self._mode = "learn"
        return self.table.epsilon_greedy(state, self.config.epsilon, self.rng)

    def observe(self, state, action, reward, next_state, features, done) -> None:
        self.table.update(state, action, reward, next_state, done)
        self.ret += self.config.gamma ** self.h * reward
        self.h += 1
        self.psi *= self.config.upsilon

    def greedy_policy(self) -> np.ndarray:
        """What the agent has learned: the greedy policy of its Q-table."""
        return self.table.policy()

    def _choose(self) -> int:
        """The policy for this episode: softmax of tau * W (PRQ), or always the source."""
        if self.config.selection == "reuse":
            return 0
        z = self.tau * self.gain
        p = np.exp(z - z.max())
        p /= p.sum()
        return int(self.rng.choice(p.size, p=p))

    def _close_episode(self) -> None:
        k = self.chosen
        self.gain[k] = (self.gain[k] * self.uses[k] + self.ret) / (self.uses[k] + 1)
        self.uses[k] += 1
        self.tau += self.config.delta_tau


def build(env, source, rng, config: PPRConfig, bus) -> PPRAgent:
    return PPRAgent(n_states(env), n_actions(env), source.source_policy[None, :], config, rng)
