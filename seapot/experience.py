"""What the agent has seen of the target task, pooled across task slices.

An env whose state is a pose times task variables (voxelhome's pick-and-place: (cell, heading)
x (item place, destination)) says so with `task_slices` K: state s is pose s // K in slice
s % K. Moving round a sofa is the same in all 20 slices of the household, so a transition seen
in one slice is recorded in every slice, and the sofa is learned once instead of 20 times.

What may be pooled is read off the source model, not assumed: a pair (pose, a) is shared when
its source outcomes are the same in every slice (same next poses, counts, ends and rewards, and
the slice kept). Pick up and put down differ between slices (the item is here in one slice
only), as does stepping onto a landmark that is the goal in one slice; they are kept apart.
"""

from __future__ import annotations

import numpy as np

from seapot.model import TabularModel

_MIX = np.uint64(0x9E3779B97F4A7C15)


class TaskSlices:
    """The slice structure of a state space, and which pairs behave alike in every slice.

    Args:
        source: the source task's `SourceKnowledge` (its CSR rows, rewards and ends).
        slices: K, the env's `task_slices` (1: nothing is pooled).
    """

    def __init__(self, source, slices: int = 1) -> None:
        S, A = source.n_states, source.n_actions
        self.n_states, self.n_actions = S, A
        self.k = int(slices) if slices and S % int(slices) == 0 else 1
        self.shared = np.zeros((S // self.k, A), bool)
        self._offsets = np.arange(self.k)
        if self.k > 1:
            sig = _row_signatures(source, self.k).reshape(S // self.k, self.k, A)
            self.shared = ((sig == sig[:, :1, :]) & (sig != _BROKEN)).all(axis=1)

    def copies(self, s: int, a: int, s2: int) -> tuple[np.ndarray, np.ndarray]:
        """The (state, next state) pairs one observed transition stands for."""
        k = self.k
        if k == 1 or s % k != s2 % k or not self.shared[s // k, a]:
            return np.array([s], np.int64), np.array([s2], np.int64)
        return (s // k) * k + self._offsets, (s2 // k) * k + self._offsets

    def pose_states(self, s: int) -> np.ndarray:
        """Every state with the pose of `s` (itself alone without slices)."""
        k = self.k
        return (s // k) * k + np.arange(k)


_BROKEN = np.uint64(1)  # the signature of a row that leaves its slice: never shared


def _row_signatures(source, k: int) -> np.ndarray:
    """An order-free hash of each pair's source row, up to the slice (S * A,)."""
    S, A = source.n_states, source.n_actions
    lengths = np.diff(source.reach_ptr)
    pair = np.repeat(np.arange(S * A), lengths)
    state = pair // A
    nxt = source.reach_next.astype(np.int64)
    fields = np.stack([nxt // k - state // k, source.reach_count, source.reach_done.astype(np.int64),
                       np.rint(source.reach_reward * 1e6).astype(np.int64)], axis=1).astype(np.uint64)
    h = np.zeros(nxt.size, np.uint64)
    with np.errstate(over="ignore"):
        for col in fields.T:
            h = (h ^ col) * _MIX
            h ^= h >> np.uint64(29)
    sig = np.zeros(S * A, np.uint64)
    with np.errstate(over="ignore"):
        np.add.at(sig, pair, h)
    leaves = np.zeros(S * A, bool)
    np.logical_or.at(leaves, pair, nxt % k != state % k)
    sig[leaves] = _BROKEN
    return sig


class Experience:
    """Counts of every transition seen in the target, recorded in each slice it stands for.

    Attributes:
        seen: the counts as a `TabularModel` (outcome next states, ends, rewards, visits).
        slices: the `TaskSlices` that say where a transition is recorded.
    """

    def __init__(self, slices: TaskSlices, capacity: int = 3) -> None:
        self.slices = slices
        # Room for as many outcomes a pair as the source saw: widening copies every array.
        self.seen = TabularModel(slices.n_states, slices.n_actions, capacity)

    def record(self, s: int, a: int, r: float, s2: int, done: bool) -> tuple[np.ndarray, np.ndarray]:
        """Record a transition; returns the (state, next state) pairs it was recorded at."""
        states, nexts = self.slices.copies(s, a, s2)
        self.seen.update_many(states, a, r, nexts, done)
        return states, nexts

    def forget(self, s: int, a: int, s2: int) -> None:
        """Forget what was seen of (s, a), in every slice the transition (s, a, s2) stands for."""
        for x in self.slices.copies(s, a, s2)[0].tolist():
            self.seen.forget(x, a)

    def visits(self, s: int, a: int) -> int:
        return int(self.seen.total[s, a])
