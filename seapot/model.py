"""A learned tabular model: visit counts and mean rewards per (s, a, s'), stored sparsely.

Most state-action pairs in a house reach one to three successors, so instead of an (S, A, S)
table the model keeps K slots per pair (the same padded layout as `seapot.mdp.TabularMDP`) and
widens K only when some pair meets a successor more than K. A slot is one (s', done) outcome:
the same next state reached by a transition that ends the episode and by one that does not are
different outcomes, as their values differ. The model also keeps, for every state, the list of
(state, action) pairs that have led to it: prioritised sweeping walks these backwards.
"""

from __future__ import annotations

import numba
import numpy as np

from seapot.mdp import TabularMDP


class TabularModel:
    """Counts of (s, a) -> (s', done) outcomes with summed rewards, growing as the agent explores.

    Attributes:
        succ: int32 (S, A, K) outcome next states (0 on unused slots).
        done: bool (S, A, K) outcome ended the episode.
        count: int64 (S, A, K) times each outcome was observed (0 marks an unused slot).
        reward_sum: float64 (S, A, K) sum of rewards observed with each outcome.
        total: int64 (S, A) visits of each pair.
        n_slots: int32 (S, A) used slots per pair.
        pred_head, pred_next, pred_pair, pred_slot: predecessor lists. pred_head[s'] is the
            first edge into s' (-1 for none); an edge e says pair pred_pair[e] = s * A + a
            reached s' in its slot pred_slot[e]; pred_next[e] is the next edge into s'.
    """

    def __init__(self, n_states: int, n_actions: int, capacity: int = 1) -> None:
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        shape = (self.n_states, self.n_actions, max(1, int(capacity)))
        self.succ = np.zeros(shape, np.int32)
        self.done = np.zeros(shape, np.bool_)
        self.count = np.zeros(shape, np.int64)
        self.reward_sum = np.zeros(shape)
        self.total = np.zeros(shape[:2], np.int64)
        self.n_slots = np.zeros(shape[:2], np.int32)
        self.pred_head = np.full(self.n_states, -1, np.int64)
        self.pred_next = np.full(1024, -1, np.int64)
        self.pred_pair = np.zeros(1024, np.int64)
        self.pred_slot = np.zeros(1024, np.int32)
        self.n_edges = 0

    @property
    def capacity(self) -> int:
        """K, the number of outcome slots per pair."""
        return self.succ.shape[2]

    @property
    def predecessors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(head, next, pair, slot) arrays, the form `PrioritizedSweeper.run` takes."""
        return self.pred_head, self.pred_next, self.pred_pair, self.pred_slot

    def update(self, s: int, a: int, r: float, s2: int, done: bool) -> int:
        """Record one transition; returns the outcome slot it went to.

        May widen K (when a pair meets a new outcome with all its slots used): callers that
        keep arrays of the model's shape check `capacity` afterwards.
        """
        k = _record(self.succ, self.done, self.count, self.reward_sum, self.total,
                    self.n_slots, s, a, float(r), s2, bool(done))
        if k == -1:  # a new outcome and no free slot
            self._widen(self.capacity + 1)
            k = _record(self.succ, self.done, self.count, self.reward_sum, self.total,
                        self.n_slots, s, a, float(r), s2, bool(done))
        if self.count[s, a, k] == 1:
            self._add_edge(s2, s * self.n_actions + a, k)
        return int(k)

    def update_many(self, states: np.ndarray, a: int, r: float, nexts: np.ndarray, done: bool) -> None:
        """Record the same transition at several (state, next state) pairs (task slices) at once.

        Predecessor lists are not kept for these: a model fed this way is a count store.
        """
        while True:
            i = _record_many(self.succ, self.done, self.count, self.reward_sum, self.total,
                             self.n_slots, states, a, float(r), nexts, bool(done))
            if i == states.size:
                return
            self._widen(self.capacity + 1)  # copy i met a new outcome with no free slot
            states, nexts = states[i:], nexts[i:]

    def forget(self, s: int, a: int) -> None:
        """Drop every count of (s, a) (what was seen of it no longer holds)."""
        self.count[s, a] = 0
        self.reward_sum[s, a] = 0.0
        self.total[s, a] = 0
        self.n_slots[s, a] = 0

    def visits(self, s: int, a: int) -> int:
        return int(self.total[s, a])

    def successors(self, s: int, a: int) -> np.ndarray:
        """The distinct next states observed from (s, a), in the order first seen."""
        n = self.n_slots[s, a]
        return np.unique(self.succ[s, a, :n]) if n else np.zeros(0, np.int32)

    def distribution(self, s: int, a: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The empirical outcome distribution of (s, a): (next states, probabilities, done)."""
        n = self.n_slots[s, a]
        tot = self.total[s, a]
        if tot == 0:
            return np.zeros(0, np.int32), np.zeros(0), np.zeros(0, bool)
        return self.succ[s, a, :n].copy(), self.count[s, a, :n] / tot, self.done[s, a, :n].copy()

    def mean_reward(self, s: int, a: int) -> float:
        """Average reward of (s, a) over its visits (0 if never visited)."""
        tot = self.total[s, a]
        return float(self.reward_sum[s, a].sum() / tot) if tot else 0.0

    def empirical_mdp(self) -> TabularMDP:
        """The maximum-likelihood MDP; unvisited pairs have no outcome (all probabilities 0)."""
        tot = np.maximum(self.total, 1)[:, :, None].astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean_r = np.where(self.count > 0, self.reward_sum / np.maximum(self.count, 1), 0.0)
        return TabularMDP(self.succ.astype(np.int64), self.count / tot, mean_r, self.done.copy())

    def _widen(self, k_new: int) -> None:
        pad = ((0, 0), (0, 0), (0, k_new - self.capacity))
        self.succ = np.pad(self.succ, pad)
        self.done = np.pad(self.done, pad)
        self.count = np.pad(self.count, pad)
        self.reward_sum = np.pad(self.reward_sum, pad)

    def grow_edges(self) -> None:
        """Double the room for predecessor edges (what adding one to a full list does first)."""
        grow = self.pred_next.shape[0]
        self.pred_next = np.concatenate([self.pred_next, np.full(grow, -1, np.int64)])
        self.pred_pair = np.concatenate([self.pred_pair, np.zeros(grow, np.int64)])
        self.pred_slot = np.concatenate([self.pred_slot, np.zeros(grow, np.int32)])

    def _add_edge(self, s2: int, pair: int, k: int) -> None:
        e = self.n_edges
        if e == self.pred_next.shape[0]:
            self.grow_edges()
        self.pred_pair[e] = pair
        self.pred_slot[e] = k
        self.pred_next[e] = self.pred_head[s2]
        self.pred_head[s2] = e
        self.n_edges = e + 1


@numba.njit(cache=True)
def _record(succ, done, count, reward_sum, total, n_slots, s, a, r, s2, d):
    n = n_slots[s, a]
    for k in range(n):
        if succ[s, a, k] == s2 and done[s, a, k] == d:
            count[s, a, k] += 1
            reward_sum[s, a, k] += r
            total[s, a] += 1
            return k
    if n == succ.shape[2]:
        return -1
    succ[s, a, n] = s2
    done[s, a, n] = d
    count[s, a, n] = 1
    reward_sum[s, a, n] = r
    total[s, a] += 1
    n_slots[s, a] = n + 1
    return n


@numba.njit(cache=True)
def _link(pred_head, pred_next, pred_pair, pred_slot, n_edges, s2, pair, k):
    """`TabularModel._add_edge` in compiled code (room checked by the caller); returns the edges."""
    pred_pair[n_edges] = pair
    pred_slot[n_edges] = k
    pred_next[n_edges] = pred_head[s2]
    pred_head[s2] = n_edges
    return n_edges + 1


@numba.njit(cache=True)
def _record_many(succ, done, count, reward_sum, total, n_slots, states, a, r, nexts, d):
    for i in range(states.shape[0]):
        if _record(succ, done, count, reward_sum, total, n_slots, states[i], a, r, nexts[i], d) == -1:
            return i
    return states.shape[0]
