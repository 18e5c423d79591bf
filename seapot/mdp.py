"""A fully known tabular MDP as padded (S, A, K) arrays, and the exact solver entry point.

Every MDP in seapot, true or learned, is stored the same way: for each state-action pair up
to K successors, each with a probability, a reward and a `done` flag (the transition ends the
episode, so nothing is worth anything after it). Padding has probability 0. This is the layout
the planning kernels in `seapot.planning` read, and the layout voxelhome's
`transition_table()` returns, so the true model of a world and a model learned by R-MAX can be
solved, compared and evaluated by the same code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class TabularMDP:
    """An MDP <S, A, T, R> with terminal transitions, K successors per pair (padded).

    Attributes:
        next_state: int64 (S, A, K) successor indices (padding points at state 0).
        prob: float64 (S, A, K) T(s, a, s'); each (s, a) row sums to 1 (or 0 for a pair
            that does not exist).
        reward: float64 (S, A, K) reward of that transition.
        done: bool (S, A, K) the transition ends the episode (value 0 after it).
    """

    next_state: np.ndarray
    prob: np.ndarray
    reward: np.ndarray
    done: np.ndarray

    def __post_init__(self) -> None:
        shape = self.next_state.shape
        if len(shape) != 3 or any(a.shape != shape for a in (self.prob, self.reward, self.done)):
            raise ConfigError(
                "TabularMDP needs next_state, prob, reward and done of one shape (S, A, K); got "
                f"{[a.shape for a in (self.next_state, self.prob, self.reward, self.done)]}"
            )

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def max_successors(self) -> int:
        return self.next_state.shape[2]

    def expected_reward(self) -> np.ndarray:
        """R(s, a) = sum over s' of T(s, a, s') r(s, a, s'), shape (S, A)."""
        return (self.prob * self.reward).sum(axis=2)

    def continuation(self) -> np.ndarray:
        """T(s, a, s') on transitions that do not end the episode, shape (S, A, K)."""
        return np.where(self.done, 0.0, self.prob)

    def successors(self, s: int, a: int) -> np.ndarray:
        """The states (s, a) can reach, T(s, a, s') > 0, without duplicates."""
        return np.unique(self.next_state[s, a][self.prob[s, a] > 0])

    def sample(self, s: int, a: int, rng: np.random.Generator) -> tuple[int, float, bool]:
        """One transition from (s, a): (next state, reward, done)."""
        k = int(np.searchsorted(np.cumsum(self.prob[s, a]), rng.random(), side="right"))
        k = min(k, self.max_successors - 1)
        return int(self.next_state[s, a, k]), float(self.reward[s, a, k]), bool(self.done[s, a, k])

    @classmethod
    def from_gymnasium_P(
        cls, P: Mapping[int, Mapping[int, Sequence[tuple]]], n_states: int, n_actions: int
    ) -> TabularMDP:
        """From a toy-text table `P[s][a] = [(prob, next, reward, terminated), ...]`.

        Entries with the same (next, terminated) are merged, as FrozenLake lists a wall bump
        twice; their reward is probability-weighted.
        """
        rows: list[list[list[tuple[float, int, float, bool]]]] = []
        width = 1
        for s in range(n_states):
            row = []
            for a in range(n_actions):
                merged: dict[tuple[int, bool], list[float]] = {}
                for p, s2, r, term in P[s][a]:
                    acc = merged.setdefault((int(s2), bool(term)), [0.0, 0.0])
                    acc[0] += float(p)
                    acc[1] += float(p) * float(r)
                entries = [(pr, s2, (pr_r / pr if pr > 0 else 0.0), d)
                           for (s2, d), (pr, pr_r) in merged.items()]
                width = max(width, len(entries))
                row.append(entries)
            rows.append(row)
        shape = (n_states, n_actions, width)
        nxt, prob = np.zeros(shape, np.int64), np.zeros(shape)
        rew, done = np.zeros(shape), np.zeros(shape, bool)
        for s, row in enumerate(rows):
            for a, entries in enumerate(row):
                for k, (p, s2, r, d) in enumerate(entries):
                    nxt[s, a, k], prob[s, a, k], rew[s, a, k], done[s, a, k] = s2, p, r, d
        return cls(nxt, prob, rew, done)

    @classmethod
    def from_gymnasium_env(cls, env: Any) -> TabularMDP:
        """The true model of a toy-text env (FrozenLake, Taxi, CliffWalking) via `unwrapped.P`."""
        from seapot.envs.wrappers import find

        P = find(env, "P")
        if P is None:
            raise ConfigError(f"{env.unwrapped!r} has no transition table `P`; toy-text envs such as "
                              "FrozenLake-v1 and Taxi-v4 have one")
        return cls.from_gymnasium_P(P, int(env.observation_space.n), int(env.action_space.n))

    @classmethod
    def from_transition_table(cls, table: Any) -> TabularMDP:
        """From an object with arrays next_state, prob, reward, done of shape (S, A, K).

        This is what voxelhome's `env.unwrapped.transition_table()` returns.
        """
        return cls(
            np.ascontiguousarray(table.next_state, dtype=np.int64),
            np.ascontiguousarray(table.prob, dtype=np.float64),
            np.ascontiguousarray(table.reward, dtype=np.float64),
            np.ascontiguousarray(table.done, dtype=bool),
        )


@dataclass(frozen=True)
class Solution:
    """The result of solving an MDP: V, Q, the greedy policy and how many sweeps it took."""

    value: np.ndarray  # (S,)
    q: np.ndarray  # (S, A)
    policy: np.ndarray  # (S,) int64, greedy in q, lowest action index on ties
    sweeps: int


def solve(
    mdp: TabularMDP, gamma: float = 0.95, tol: float = 1e-6, value0: np.ndarray | None = None
) -> Solution:
    """Solve a fully known MDP by value iteration (Gauss-Seidel, see `seapot.planning`).

    Args:
        mdp: the model.
        gamma: discount factor in [0, 1).
        tol: the returned value is within `tol` of the optimal value in max norm.
        value0: a warm start (any previous value function of the same size).

    Returns:
        The optimal value, its Q-values and greedy policy.
    """
    from seapot import planning

    kernel = planning.PlanningArrays.from_mdp(mdp)
    value, sweeps = planning.value_iteration(kernel, gamma=gamma, tol=tol, value0=value0)
    q = planning.q_values(kernel, value, gamma)
    return Solution(value, q, q.argmax(axis=1), sweeps)


def evaluate_policy(
    mdp: TabularMDP,
    policy: np.ndarray,
    start: np.ndarray,
    horizon: int,
    gamma: float = 1.0,
) -> float:
    """Exact expected return of a deterministic policy over at most `horizon` steps.

    This is the figure an episode with a time limit reports on average: the sum of rewards
    (discounted by `gamma`, 1 by default) until a terminal transition or `horizon` steps.

    Args:
        mdp: the true model.
        policy: (S,) action per state.
        start: (S,) initial state distribution.
        horizon: the episode's step limit.
        gamma: discount of the return.
    """
    s_idx = np.arange(mdp.n_states)
    pol = np.asarray(policy, dtype=np.int64)
    nxt = mdp.next_state[s_idx, pol]  # (S, K)
    cont = mdp.continuation()[s_idx, pol]
    r = mdp.expected_reward()[s_idx, pol]
    # v_h(s): expected return of h remaining steps; v_{h+1} = r + gamma * P_pi v_h.
    v = np.zeros(mdp.n_states)
    for _ in range(horizon):
        v = r + gamma * (cont * v[nxt]).sum(axis=1)
    return float(np.asarray(start, dtype=np.float64) @ v)
