"""Sub-space extraction (paper section 3.2): the n-step closure, its frontier and local goals.

From the state where a change was detected, the source task's one-step reachability is
expanded breadth-first for n actions (Definitions 3.1-3.3). The states one action beyond the
closure are its frontier (Definition 3.4); they are the local goals (Lemma 3.6), ordered by a
potential (Lemma 3.7). Together with an action subset A' they define the sub-space MDP
M' = <S', A', T', R'> of Theorem 3.8, whose T' the agent then learns by exploring. The BFS works
on whole levels at once (numpy gathers over the padded successor array), so a closure of a few
hundred states costs tens of microseconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class Reachability:
    """One-step reachability of a task: for each (s, a) the next states observed.

    Attributes:
        succ: int (S, A, K) successor states, padded.
        known: bool (S, A, K) which slots hold an observed successor.
    """

    succ: np.ndarray
    known: np.ndarray

    @property
    def n_states(self) -> int:
        return self.succ.shape[0]

    @property
    def n_actions(self) -> int:
        return self.succ.shape[1]

    @classmethod
    def from_model(cls, next_state: np.ndarray, weight: np.ndarray) -> Reachability:
        """From padded (S, A, K) successors and their probabilities or counts (> 0: observed)."""
        return cls(np.asarray(next_state), np.asarray(weight) > 0)

    @classmethod
    def from_csr(cls, ptr: np.ndarray, nxt: np.ndarray, n_states: int, n_actions: int) -> Reachability:
        """From CSR rows over pairs p = s * A + a (the source knowledge file's layout)."""
        lengths = np.diff(ptr)
        k = max(int(lengths.max(initial=0)), 1)
        succ = np.zeros((n_states * n_actions, k), np.int64)
        known = np.arange(k)[None, :] < lengths[:, None]
        succ[known] = nxt
        return cls(succ.reshape(n_states, n_actions, k), known.reshape(n_states, n_actions, k))

    def successors(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Distinct states reachable in one action of `actions` from any of `states`."""
        sub = self.succ[states][:, actions]
        return np.unique(sub[self.known[states][:, actions]])


def closure(reach: Reachability, state: int, n: int, actions: np.ndarray,
            stop: np.ndarray | None = None) -> np.ndarray:
    """C^n(state): the states reachable from `state` in at most n actions of `actions`, sorted.

    Includes `state` itself (zero actions). States marked in `stop` are reached but not
    expanded further (see `extract_subspace`).
    """
    if n < 0:
        raise ConfigError(f"closure size n must be >= 0, got {n}")
    no_stop = np.zeros(1, bool)
    return _bfs(reach.succ, reach.known, int(state), int(n), np.asarray(actions, dtype=np.int64),
                no_stop if stop is None else stop, stop is not None)


def frontier(reach: Reachability, closure_states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """F(C): states one action of `actions` away from the closure and outside it, sorted."""
    return _frontier(reach.succ, reach.known, np.asarray(closure_states, dtype=np.int64),
                     np.asarray(actions, dtype=np.int64))


# Level-by-level BFS in compiled loops: a closure is tens to hundreds of states, where numpy's
# per-call overhead (a few microseconds a gather) would cost more than the search itself.
@numba.njit(cache=True)
def _bfs(succ, known, start, n, actions, stop, use_stop):
    mark = np.zeros(succ.shape[0], np.bool_)
    order = np.empty(succ.shape[0], np.int64)
    mark[start] = True
    order[0] = start
    lo, hi, count = 0, 1, 1
    for _ in range(n):
        for i in range(lo, hi):
            s = order[i]
            if use_stop and i > 0 and stop[s]:
                continue  # reached, not expanded
            for a in actions:
                for k in range(succ.shape[2]):
                    if known[s, a, k]:
                        t = succ[s, a, k]
                        if not mark[t]:
                            mark[t] = True
                            order[count] = t
                            count += 1
        lo, hi = hi, count
        if lo == hi:
            break
    return _sorted(order, count)


@numba.njit(cache=True)
def _frontier(succ, known, members, actions):
    inside = np.zeros(succ.shape[0], np.bool_)
    inside[members] = True
    seen = np.zeros(succ.shape[0], np.bool_)
    out = np.empty(succ.shape[0], np.int64)
    count = 0
    for s in members:
        for a in actions:
            for k in range(succ.shape[2]):
                if known[s, a, k]:
                    t = succ[s, a, k]
                    if not inside[t] and not seen[t]:
                        seen[t] = True
                        out[count] = t
                        count += 1
    return _sorted(out, count)


@numba.njit(cache=True)
def _sorted(x, count):
    """A sorted copy of x[:count] (distinct states), by heapsort: numba's np.sort took 1.3 s
    to compile, on the viewer's cold start; this takes a tenth of it."""
    out = x[:count].copy()
    for start in range(count // 2 - 1, -1, -1):
        _sift(out, start, count)
    for end in range(count - 1, 0, -1):
        out[0], out[end] = out[end], out[0]
        _sift(out, 0, end)
    return out


@numba.njit(cache=True, inline="always")
def _sift(a, root, end):
    """Move a[root] down the max-heap a[:end]."""
    while True:
        child = 2 * root + 1
        if child >= end:
            return
        if child + 1 < end and a[child + 1] > a[child]:
            child += 1
        if a[root] >= a[child]:
            return
        a[root], a[child] = a[child], a[root]
        root = child


@dataclass
class Subspace:
    """A sub-space MDP's states, actions and goals, with the parent <-> local lookup table.

    Local indices list the closure first, then the frontier, then states met while exploring
    (`add_state`): the paper's look-up table between parent and sub-space states.

    Attributes:
        id: a number unique within one agent.
        state: where it was extracted (where the change was detected).
        n: closure size used.
        closure: parent indices of S' (sorted at extraction).
        frontier: parent indices of the frontier states.
        local_goals: frontier states ordered by decreasing potential.
        potentials: the potential of each local goal, same order.
        actions: A', the parent actions available inside.
    """

    id: int
    state: int
    n: int
    closure: np.ndarray
    frontier: np.ndarray
    local_goals: np.ndarray
    potentials: np.ndarray
    actions: np.ndarray
    parent: list[int] = field(default_factory=list, repr=False)
    _local: dict[int, int] = field(default_factory=dict, repr=False)
    _in_closure: set[int] = field(default_factory=set, repr=False)

    def __post_init__(self) -> None:
        self.parent = [int(s) for s in self.closure] + [int(s) for s in self.frontier]
        self._local = {s: i for i, s in enumerate(self.parent)}
        self._in_closure = {int(s) for s in self.closure}

    def __contains__(self, state: int) -> bool:
        """True for states of the closure (where the local policy applies)."""
        return state in self._in_closure  # numpy ints hash and compare as ints do

    def to_local(self, state: int) -> int | None:
        """The sub-space index of a closure or frontier state, or None outside both."""
        return self._local.get(int(state))

    def to_parent(self, local: int) -> int:
        return self.parent[local]

    def is_goal(self, state: int) -> bool:
        return bool((self.local_goals == int(state)).any())

    def add_state(self, state: int, potential: float | None = None) -> int:
        """Grow the sub-space by a state met while exploring; returns its local index.

        With a potential it becomes a local goal (a known state to hand back from); without,
        a closure state (one the source never reached, so there is no policy to hand to).
        """
        state = int(state)
        if state not in self._local:
            self._local[state] = len(self.parent)
            self.parent.append(state)
            if potential is None:
                self.closure = np.append(self.closure, state)
                self._in_closure.add(state)
            else:
                self.frontier = np.append(self.frontier, state)
                order = np.argsort(-np.append(self.potentials, potential), kind="stable")
                self.local_goals = np.append(self.local_goals, state)[order]
                self.potentials = np.append(self.potentials, potential)[order]
        return self._local[state]

    @property
    def size(self) -> int:
        return len(self.closure)

    @property
    def n_local(self) -> int:
        return len(self.parent)


def extract_subspace(
    reach: Reachability,
    state: int,
    n: int,
    actions: np.ndarray,
    potential,
    subspace_id: int = 0,
    exits: np.ndarray | None = None,
) -> Subspace:
    """Extract (C^n(state), G) with goals ordered by `potential` (Theorem 3.8).

    Args:
        reach: the source task's one-step reachability.
        state: where the change was detected.
        n: closure size.
        actions: A' (parent action indices usable inside the sub-space).
        potential: callable mapping an array of states to their potentials (higher is preferred).
        subspace_id: a label carried in events.
        exits: bool (S,), states where the source policy acts outside A' (a pick up, say).
            M' cannot act there, so such states end it: they join the frontier as local goals
            (handing back to the source policy for that action) instead of the closure.
    """
    actions = np.asarray(actions, dtype=np.int64)
    c = closure(reach, state, n, actions, exits)
    if exits is not None:
        c = c[~exits[c] | (c == state)]
    f = frontier(reach, c, actions)
    phi = np.asarray(potential(f), dtype=np.float64) if f.size else np.zeros(0)
    order = np.argsort(-phi, kind="stable")
    return Subspace(subspace_id, int(state), int(n), c, f, f[order], phi[order], actions)
