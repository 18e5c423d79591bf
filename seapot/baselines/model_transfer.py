"""Model transfer: the source model as a prior, patched where the target contradicts it.

What reusing the source's *model* buys without SEAPoT's change detection, sub-spaces or
selective exploration. The agent acts greedily in the source model (its reach counts), the
source policy's action on ties. When a pair leads somewhere the source never saw it lead, its
row is replaced by what the target has shown of that pair (every observation, also later ones)
and the whole model is replanned by warm-started value iteration. Each pair is patched on its
own: nothing is shared between task slices or between pairs that lead to the same new hole.

An outcome is "seen" in the source only with the same next state and the same `done`
(`SourceKnowledge.reach_done`), so a cell that became a hole is learnt as well.

It plans and acts over the task's actions only (`seapot.baselines.common.task_actions`), like
every method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seapot.baselines.common import action_mask
from seapot.exceptions import ConfigError
from seapot.model import TabularModel
from seapot.planning import PlanningArrays, backward_order, q_state, q_values, value_iteration

TIE = 1e-6  # Q-values this close count as equal (value iteration's own tolerance)


@dataclass(frozen=True)
class ModelTransferConfig:
    """Model transfer's parameters.

    Attributes:
        gamma: discount of the planning (the source's, 0.95, so its Q reads back right).
    """

    gamma: float = 0.95

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"model_transfer: gamma must be in [0, 1), got {self.gamma}")


class ModelTransferAgent:
    """Greedy planning in the source model, with the rows the target contradicted patched.

    Args:
        source: the source task's knowledge.
        config: parameters.
        allowed: bool (A,): the task's actions (default: all).
    """

    name = "model_transfer"

    def __init__(self, source, config: ModelTransferConfig = ModelTransferConfig(),
                 allowed: np.ndarray | None = None) -> None:
        self.source, self.config = source, config
        self.policy = np.asarray(source.source_policy, dtype=np.int64)
        S, A = source.n_states, source.n_actions
        mdp = source.as_mdp()
        K = mdp.max_successors
        succ = np.ascontiguousarray(mdp.next_state, dtype=np.int32)
        cont = mdp.continuation()
        usable = source.tried() if allowed is None else source.tried() & np.asarray(allowed, bool)
        rsa = np.where(usable, mdp.expected_reward(), -np.inf)  # untried or not the task's: no option
        self.arrays = PlanningArrays(succ, cont, rsa, backward_order(succ, cont))
        self.value = np.asarray(source.value, dtype=np.float64)
        self.seen = TabularModel(S, A, capacity=K)  # every target observation of every pair
        self.patched = np.zeros((S, A), bool)
        self.replans = 0
        self.mode = "source"
        self._replan()

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        pass

    def act(self, state: int) -> int:
        a = self.arrays
        q = q_state(a.succ, a.cont, a.rsa, self.value, state, self.config.gamma)
        src = int(self.policy[state])
        best = src if q[src] >= q.max() - TIE else int(q.argmax())
        self.mode = "source" if best == src else "learn"
        return best

    def observe(self, state, action, reward, next_state, features, done) -> None:
        s, a = int(state), int(action)
        self.seen.update(s, a, reward, int(next_state), bool(done))
        if not self.patched[s, a]:
            if self._seen_in_source(s, a, int(next_state), bool(done)):
                return  # the source model already allows this
            self.patched[s, a] = True
        self._patch(s, a)
        self._replan()

    def greedy_policy(self) -> np.ndarray:
        """The action `act` takes in every state (for exact evaluation)."""
        q = q_values(self.arrays, self.value, self.config.gamma)
        src = q[np.arange(q.shape[0]), self.policy]
        return np.where(src >= q.max(axis=1) - TIE, self.policy, q.argmax(axis=1))

    def _seen_in_source(self, s: int, a: int, s2: int, done: bool) -> bool:
        p = s * self.source.n_actions + a
        lo, hi = self.source.reach_ptr[p], self.source.reach_ptr[p + 1]
        return bool(np.any((self.source.reach_next[lo:hi] == s2) & (self.source.reach_done[lo:hi] == done)))

    def _patch(self, s: int, a: int) -> None:
        """Pair (s, a)'s row becomes its empirical distribution in the target."""
        m, arr = self.seen, self.arrays
        n, total = int(m.n_slots[s, a]), m.total[s, a]
        if n > arr.succ.shape[2]:  # more outcomes than the source ever had for a pair
            pad = ((0, 0), (0, 0), (0, n - arr.succ.shape[2]))
            arr.succ, arr.cont = np.pad(arr.succ, pad), np.pad(arr.cont, pad)
        arr.succ[s, a] = s
        arr.cont[s, a] = 0.0
        arr.succ[s, a, :n] = m.succ[s, a, :n]
        arr.cont[s, a, :n] = np.where(m.done[s, a, :n], 0.0, m.count[s, a, :n] / total)
        arr.rsa[s, a] = m.reward_sum[s, a, :n].sum() / total

    def _replan(self) -> None:
        """Re-solve the whole model, starting from the last values."""
        self.arrays.order = backward_order(self.arrays.succ, self.arrays.cont)
        self.value, _ = value_iteration(self.arrays, self.config.gamma, value0=self.value)
        self.replans += 1


def build(env, source, rng, config: ModelTransferConfig, bus) -> ModelTransferAgent:
    return ModelTransferAgent(source, config, action_mask(env))
