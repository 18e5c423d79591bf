"""The tabular Q-learning core the model-free baselines share (PPR, reward shaping, Dyna-Q).

One (S, A) table, epsilon-greedy selection over the task's actions with ties broken at random,
and the one-step Q-learning update. Ties matter more than they look: a fresh table is constant,
and breaking ties by the lowest index would send every untried state "forward" (action 0),
which is not what any of the baselines' papers describe.

The table starts at `q0`; the baselines pass `seapot.baselines.common.initial_value`,
r_step / (1 - gamma), unless told otherwise. Actions outside the task's set (`actions`) are
-inf in the table, so that no choice, no max over a next state and no greedy policy ever
counts them, and neither the greedy nor the random choice ever takes them.
"""

from __future__ import annotations

import numpy as np


class QTable:
    """Q(s, a) with epsilon-greedy action choice and Q-learning updates.

    Args:
        n_states: number of states.
        n_actions: number of actions.
        alpha: step size.
        gamma: discount.
        q0: initial value of every allowed pair.
        actions: the actions that may be chosen (default: all).
    """

    def __init__(self, n_states: int, n_actions: int, alpha: float, gamma: float, q0: float = 0.0,
                 actions: np.ndarray | None = None) -> None:
        self.n_actions = int(n_actions)
        self.actions = (np.arange(self.n_actions, dtype=np.int64) if actions is None
                        else np.asarray(actions, dtype=np.int64))
        self.allowed = np.zeros(self.n_actions, bool)
        self.allowed[self.actions] = True
        self.q = np.full((int(n_states), self.n_actions), float(q0))
        self.q[:, ~self.allowed] = -np.inf
        self.alpha, self.gamma = float(alpha), float(gamma)

    def greedy(self, s: int, rng: np.random.Generator, bias: np.ndarray | None = None) -> int:
        """argmax_a Q(s, a) (+ bias[a]) over the allowed actions, ties broken uniformly."""
        row = self.q[s] if bias is None else self.q[s] + bias
        top = row.max()
        best = np.flatnonzero(row >= top - 1e-12)
        return int(best[0]) if best.size == 1 else int(best[rng.integers(best.size)])

    def epsilon_greedy(self, s: int, epsilon: float, rng: np.random.Generator,
                       bias: np.ndarray | None = None) -> int:
        """A uniformly random allowed action with probability epsilon, else the greedy one."""
        if epsilon > 0.0 and rng.random() < epsilon:
            return int(self.actions[rng.integers(self.actions.size)])
        return self.greedy(s, rng, bias)

    def update(self, s: int, a: int, r: float, s2: int, done: bool) -> None:
        """Q(s, a) += alpha (r + gamma max_a' Q(s', a') - Q(s, a)); no bootstrap past a terminal."""
        target = r if done else r + self.gamma * self.q[s2].max()
        self.q[s, a] += self.alpha * (target - self.q[s, a])

    def policy(self) -> np.ndarray:
        """The greedy action of every state (lowest index on ties), shape (S,)."""
        return self.q.argmax(axis=1)
