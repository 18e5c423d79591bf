"""Policy transfer using reward shaping (Brys, Harutyunyan, Taylor and Nowe 2015).

The source policy becomes advice: a reward R_adv(s, a) = scale if a is the source policy's
action in s, else 0. Advice of that shape is not potential-based, so it could change what is
optimal; the paper turns it into a dynamic potential-based shaping (Harutyunyan et al.
2015): a potential Phi(s, a) is learned on-line, by SARSA, as the value of -R_adv
(Phi(s, a) += beta (-R_adv(s, a) + gamma Phi(s', a') - Phi(s, a))), and the learner gets the
shaping reward F = gamma Phi_{t+1}(s', a') - Phi_t(s, a) on top of the task's reward. In
expectation F equals R_adv, so the learner is pulled towards the source policy early, while
the potential-based form keeps the target task's optimal policy optimal: following the
source into a new obstacle earns nothing in the long run, so the agent learns its way round.

The learner is SARSA (the shaping term needs the next action a', which SARSA has). Defaults:
alpha = 0.1, beta = 0.1 (the potential's step size, as fast as the learner), gamma = 0.95,
epsilon = 0.1, scale = 1 (one unit of advice per step against the -1 step cost), Q and Phi
starting at 0. The paper's experiments add eligibility traces and tile coding for continuous
states; in these tabular tasks there is no function approximation and the traces are left
out (lambda = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seapot.adapter import n_actions, n_states
from seapot.baselines.qtable import QTable
from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class RewardShapingConfig:
    """Parameters of the shaped SARSA learner.

    Attributes:
        alpha: step size of the learner's Q.
        beta: step size of the potential Phi.
        gamma: discount (of both).
        epsilon: exploration rate of the epsilon-greedy behaviour.
        scale: advice reward for taking the source policy's action.
        q0: initial Q value.
    """

    alpha: float = 0.1
    beta: float = 0.1
    gamma: float = 0.95
    epsilon: float = 0.1
    scale: float = 1.0
    q0: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 < self.alpha <= 1.0 and 0.0 < self.beta <= 1.0):
            raise ConfigError(f"reward shaping: alpha and beta must be in (0, 1], got {self.alpha}, {self.beta}")
        if not 0.0 <= self.gamma < 1.0 or not 0.0 <= self.epsilon <= 1.0:
            raise ConfigError(f"reward shaping: need 0 <= gamma < 1 and 0 <= epsilon <= 1, "
                              f"got {self.gamma}, {self.epsilon}")


class RewardShapingAgent:
    """SARSA with the source policy as dynamic potential-based advice.

    Args:
        n_states, n_actions: the target task's sizes.
        source_policy: (S,) the source task's policy.
        config: parameters.
        rng: all of the agent's randomness.
    """

    name = "rs"
    mode = "learn"

    def __init__(self, n_states: int, n_actions: int, source_policy: np.ndarray,
                 config: RewardShapingConfig, rng: np.random.Generator) -> None:
        self.config, self.rng = config, rng
        self.source_policy = np.asarray(source_policy, dtype=np.int64)
        self.table = QTable(n_states, n_actions, config.alpha, config.gamma, config.q0)
        self.phi = np.zeros((int(n_states), int(n_actions)))
        self.pending: tuple[int, int, float, int] | None = None  # (s, a, r, s') awaiting a'

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        self.pending = None  # the last step of a truncated episode has no a': no update

    def act(self, state: int) -> int:
        a = self.table.epsilon_greedy(state, self.config.epsilon, self.rng)
        if self.pending is not None:
            self._learn(*self.pending, a)
            self.pending = None
        return a

    def observe(self, state, action, reward, next_state, features, done) -> None:
        if done:
            self._learn(state, action, reward, next_state, None)
        else:
            self.pending = (int(state), int(action), float(reward), int(next_state))

    def advice(self, s: int, a: int) -> float:
        """R_adv(s, a): the source policy's vote for taking a in s."""
        return self.config.scale if self.source_policy[s] == a else 0.0

    def greedy_policy(self) -> np.ndarray:
        return self.table.policy()

    def _learn(self, s: int, a: int, r: float, s2: int, a2: int | None) -> None:
        """One SARSA step of the potential, then of the learner with F added to r."""
        c = self.config
        phi_sa = self.phi[s, a]
        phi_next = 0.0 if a2 is None else self.phi[s2, a2]
        self.phi[s, a] = phi_sa + c.beta * (-self.advice(s, a) + c.gamma * phi_next - phi_sa)
        if a2 is not None and (s2, a2) == (s, a):
            phi_next = self.phi[s, a]  # Phi_{t+1}(s', a') when it is the pair just updated
        shaping = c.gamma * phi_next - phi_sa
        q = self.table.q
        target = r + shaping + (0.0 if a2 is None else c.gamma * q[s2, a2])
        q[s, a] += c.alpha * (target - q[s, a])


def build(env, source, rng, config: RewardShapingConfig, bus) -> RewardShapingAgent:
    return RewardShapingAgent(n_states(env), n_actions(env), source.source_policy, config, rng)
