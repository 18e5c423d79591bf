"""One model of the target task: the source model, patched by what the agent sees.

SEAPoT assumes the target is the source except where something changed. So the agent's model
of the target starts as the source model (the reach counts, rewards and ends the source
artifact holds) and is patched by each transition observed, in every task slice it stands for
(`seapot.experience`). Two kinds of contradiction patch it:

- a next state the source never saw from a pair (a blocked doorway: forward stays put): that
  pair's row becomes what the target showed of it since, and keeps learning with every visit;
- a known next state that now ends the episode or pays differently (a new hole, lava): that is
  a property of arriving there, so every pair whose row leads there is patched at once. A hole
  is a hole whichever way you enter it.

Rows nothing contradicts keep the source's outcomes, learned from many visits, so slips never
make a doorway look like a wall. States the source never acted in (new ground where an
obstacle was removed, a hole that is gone) have no prior: there each action of A' is valued
optimistically until tried `m_new` times, as R-MAX values what it does not know.

The model's value is kept current by prioritised sweeping from the patched pairs; it is the
potential of a sub-space's local goals, and acting greedily in it is the composed policy.
"""

from __future__ import annotations

from enum import IntEnum

import numba
import numpy as np

from seapot import planning
from seapot.experience import Experience
from seapot.model import _record


class Verdict(IntEnum):
    """How an observed transition compares with what the source model says of it."""

    EXPECTED = 0  # an outcome the source saw, ending and paying as it did
    NEW_SUCCESSOR = 1  # a next state the source never saw from this pair
    NEW_ARRIVAL = 2  # a known next state that now ends the episode or pays differently
    NEW_GROUND = 3  # from a state the source never acted in: nothing to contradict, only learning


_VERDICTS = tuple(Verdict)


class _Edges:
    """Predecessor lists (per next state, the pairs and slots leading there), growable."""

    def __init__(self, n_states: int, targets: np.ndarray, pairs: np.ndarray, slots: np.ndarray) -> None:
        n = targets.size
        cap = max(1024, 2 * n)
        self.head = np.full(n_states, -1, np.int64)
        self.nxt = np.full(cap, -1, np.int64)
        self.pair = np.zeros(cap, np.int64)
        self.slot = np.zeros(cap, np.int32)
        order = np.argsort(targets, kind="stable")
        t = targets[order]
        same = np.flatnonzero(t[1:] == t[:-1])
        self.nxt[order[same]] = order[same + 1]
        first = np.ones(n, bool)
        first[1:] = t[1:] != t[:-1]
        self.head[t[first]] = order[first]
        self.pair[:n], self.slot[:n] = pairs, slots
        self.n = n

    def add(self, target: int, pair: int, slot: int) -> None:
        e = self.n
        if e == self.nxt.size:
            self.nxt = np.concatenate([self.nxt, np.full(e, -1, np.int64)])
            self.pair = np.concatenate([self.pair, np.zeros(e, np.int64)])
            self.slot = np.concatenate([self.slot, np.zeros(e, np.int32)])
        self.pair[e], self.slot[e] = pair, slot
        self.nxt[e], self.head[target] = self.head[target], e
        self.n = e + 1

    def reserve(self, extra: int) -> None:
        """Room for `extra` more edges (grown as `add` grows it: doubling)."""
        while self.n + extra > self.nxt.size:
            e = self.nxt.size
            self.nxt = np.concatenate([self.nxt, np.full(e, -1, np.int64)])
            self.pair = np.concatenate([self.pair, np.zeros(e, np.int64)])
            self.slot = np.concatenate([self.slot, np.zeros(e, np.int32)])

    def into(self, target: int):
        """The (pair, slot) edges into `target`."""
        e = self.head[target]
        while e >= 0:
            yield int(self.pair[e]), int(self.slot[e])
            e = self.nxt[e]

    @property
    def lists(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.head, self.nxt, self.pair, self.slot


class TargetModel:
    """The source model patched by observation, with its value kept current.

    Args:
        source: the source task's `SourceKnowledge`.
        experience: where transitions seen in the target are counted (pooled across slices).
        gamma: discount.
        actions: A', the actions tried on new ground (others are not worth trying there).
        m_new: visits after which a pair of new ground is known.
        threshold: prioritised sweeping's propagation threshold, as a fraction of the range of
            the source values (so that it means the same for -1-a-step houses and 0/1 lakes).

    Attributes:
        arrays: the model in planning layout (succ, cont, rsa).
        value: its value function.
        prob: T(s, a, s') per slot, ending outcomes included (for likeliest successors).
        patched: bool (S, A) pairs whose row is what the target showed.
        visited: bool (S,) states the source acted in.
        arrived: bool (S,) states the agent has arrived in (so what arriving does is known).
    """

    def __init__(self, source, experience: Experience, *, gamma: float = 0.95,
                 actions: np.ndarray | None = None, m_new: int = 1, threshold: float = 1e-4) -> None:
        S, A = source.n_states, source.n_actions
        self.n_states, self.n_actions, self.gamma = S, A, float(gamma)
        self.experience = experience
        self.m_new = int(m_new) if m_new > 0 else auto_m_new(source)
        self.new_actions = np.zeros(A, bool)
        self.new_actions[np.arange(A) if actions is None else np.asarray(actions, dtype=np.int64)] = True
        mdp = source.as_mdp()
        self.src_succ, self.src_prob = mdp.next_state.astype(np.int32), mdp.prob
        self.src_reward, self.src_done = mdp.reward, mdp.done
        tried = source.tried()
        self.visited = tried.any(axis=1)
        value = np.where(self.visited, np.asarray(source.value, dtype=np.float64), 0.0)
        # New ground: worth the best the source ever expected, until tried (R-MAX's optimism).
        self.new_ground_value = float(value[self.visited].max(initial=0.0))
        rsa = np.where(tried, (self.src_prob * self.src_reward).sum(axis=2), -np.inf)
        rsa[~self.visited] = np.where(self.new_actions, self.new_ground_value, -np.inf)
        cont = np.where(self.src_done, 0.0, self.src_prob)
        self.arrays = planning.PlanningArrays(self.src_succ.copy(), cont, rsa, np.arange(S, dtype=np.int32))
        self.prob = self.src_prob.copy()
        self.patched = np.zeros((S, A), bool)
        self.hoped = np.zeros((S, A), bool)  # pairs the source saw stay put, hoped open (`hope`)
        self._patched_slots = np.zeros((S, A), np.int32)
        self.arrive_done = np.full(S, -1, np.int8)  # -1: as the source says
        self.arrive_delta = np.zeros(S)
        self.arrived = np.zeros(S, bool)  # the target has shown what arriving there does
        pair, slot = np.nonzero((self.src_prob > 0).reshape(S * A, -1))  # CSR order: pair, then slot
        self.edges = _Edges(S, self.src_succ.reshape(S * A, -1)[pair, slot].astype(np.int64), pair,
                            slot.astype(np.int32))
        self.value, _ = planning.value_iteration(self.arrays, gamma=self.gamma, value0=value)
        self.pinned = np.zeros(S, bool)
        span = float(np.ptp(value[self.visited])) if self.visited.any() else 1.0
        threshold *= span if span > 0 else 1.0
        self.sweeper = planning.PrioritizedSweeper(S, self.value, threshold)
        # Q-values closer than this are a tie, which the source's action wins. Small: with
        # gamma = 0.95 a 60-step detour is worth about as much as bumping into the change
        # forever (both near -1 / (1 - gamma)), 0.04 apart in the household.
        self.tie = 0.1 * threshold

    # ---- learning ---------------------------------------------------------------------------

    def observe(self, s: int, a: int, r: float, s2: int, done: bool) -> Verdict:
        """Count a transition, patch what it contradicts, replan; returns its verdict.

        One compiled call does all of it (`_observe_common`) unless the transition needs
        what only the Python path does (a hope settled, stale counts forgotten, an arrival
        re-read, or arrays grown); both paths give the same arrays (tests/test_target_model.py).
        """
        seen, arr, edges, sw = self.experience.seen, self.arrays, self.edges, self.sweeper
        slices = self.experience.slices
        v, edges_n, size, backups = _observe_common(
            self.src_succ, self.src_prob, self.src_done, self.src_reward, self.arrive_done, self.arrive_delta,
            self.visited, self.hoped, self.patched, self.arrived, slices.k, slices.shared,
            seen.succ, seen.done, seen.count, seen.reward_sum, seen.total, seen.n_slots,
            self.m_new, self.new_ground_value, arr.succ, arr.cont, arr.rsa, self.prob, self._patched_slots,
            edges.head, edges.nxt, edges.pair, edges.slot, edges.n,
            sw.heap, sw.pos, sw.key, sw.size, self.value, sw.propagated, self.pinned, self.gamma, sw.threshold,
            s, a, float(r), s2, bool(done))
        if v < 0:
            return self._observe(s, a, r, s2, done)
        edges.n, sw.size = edges_n, size
        sw.backups += backups
        return _VERDICTS[v]

    def _observe(self, s: int, a: int, r: float, s2: int, done: bool) -> Verdict:
        """`observe` step by step, for every transition (`_observe_common` takes the usual ones)."""
        verdict, k = self.verdict(s, a, r, s2, done)
        if self.hoped[s, a] and (s2 == s or verdict == Verdict.NEW_SUCCESSOR):
            self._settle_hope(s, a, still_blocked=s2 == s)
        if verdict == Verdict.NEW_SUCCESSOR and not self.patched[s, a] and self.visited[s]:
            # The pair's first contradiction: what was seen of it before the change is stale
            # (a doorway walked through before the block was put there).
            self.experience.forget(s, a, s2)
        states, nexts = self.experience.record(s, a, r, s2, done)
        self.arrived[nexts] = True
        if verdict in (Verdict.NEW_SUCCESSOR, Verdict.NEW_GROUND) or self.patched[s, a] or not self.visited[s]:
            self._patch_all(states, a)
        elif verdict == Verdict.NEW_ARRIVAL:
            delta = r - float(self.src_reward[s, a, k])
            for t in nexts.tolist():
                self._arrive(t, bool(done), delta)
        if self.sweeper.size:
            self.sweeper.run(self.arrays, self.value, self.pinned, self.edges.lists, self.gamma)
        return verdict

    def verdict(self, s: int, a: int, r: float, s2: int, done: bool) -> tuple[Verdict, int]:
        """The verdict on (s, a) -> (s2, r, done) against the source, and the source slot."""
        v, k = _verdict(self.src_succ, self.src_prob, self.src_done, self.src_reward, self.arrive_done,
                        self.arrive_delta, self.visited, s, a, float(r), s2, bool(done))
        return _VERDICTS[v], k

    def _patch_all(self, states: np.ndarray, a: int) -> None:
        """`_patch` each of `states` (in order) for action a, in one compiled call: an
        observation patches its pair in every task slice it stands for (20 in the household),
        and 20 calls of small numpy operations were most of the paper's SEAPoT's time."""
        seen = self.experience.seen
        states = np.asarray(states, dtype=np.int64)
        ns = seen.n_slots[states, a]
        if ns.size == 0:
            return
        if int(ns.max()) >= 8:  # numpy sums 8 or more terms pairwise: leave those rows to numpy
            for x in states.tolist():
                self._patch(x, a)
            return
        width = self.arrays.succ.shape[2]
        for n in ns.tolist():  # the widenings `_patch` would make, one after another
            if n > width:
                width = n + 2
        if width != self.arrays.succ.shape[2]:
            self._widen(width - 2)
        self.edges.reserve(int(np.maximum(ns - self._patched_slots[states, a], 0).sum()))
        arr, edges, sw = self.arrays, self.edges, self.sweeper
        edges.n, sw.size = _patch_rows(
            states, a, seen.n_slots, seen.total, seen.count, seen.succ, seen.done, seen.reward_sum, self.visited,
            self.m_new, self.new_ground_value, arr.succ, arr.cont, arr.rsa, self.prob, self._patched_slots,
            self.patched, self.n_actions, edges.head, edges.nxt, edges.pair, edges.slot, edges.n,
            sw.heap, sw.pos, sw.key, sw.size)

    def _patch(self, x: int, a: int) -> None:
        """Make (x, a)'s row what the target showed of it."""
        seen = self.experience.seen
        n, total = int(seen.n_slots[x, a]), int(seen.total[x, a])
        if n > self.arrays.succ.shape[2]:
            self._widen(n)
        arr = self.arrays
        counts = seen.count[x, a, :n]
        p = counts / total
        arr.succ[x, a, :n] = seen.succ[x, a, :n]
        arr.succ[x, a, n:] = 0
        arr.cont[x, a, :n] = np.where(seen.done[x, a, :n], 0.0, p)
        arr.cont[x, a, n:] = 0.0
        arr.rsa[x, a] = seen.reward_sum[x, a, :n].sum() / total
        if not self.visited[x] and total < self.m_new:  # new ground, not yet known: optimistic
            arr.rsa[x, a], arr.cont[x, a] = self.new_ground_value, 0.0
        self.prob[x, a, :n], self.prob[x, a, n:] = p, 0.0
        pair = x * self.n_actions + a
        for k in range(self._patched_slots[x, a], n):  # slots only ever grow at the end
            self.edges.add(int(seen.succ[x, a, k]), pair, k)
        self._patched_slots[x, a] = n
        self.patched[x, a] = True
        self.sweeper.push(x)

    def unpatch_blocked(self, states: np.ndarray, actions: np.ndarray) -> int:
        """Give pairs patched as blocked (likeliest outcome: staying put) their source rows back.

        For when the sensor sees the view open up where they are: the block may be gone. What
        was seen of them is forgotten; meeting the block again patches them again. Returns how
        many pairs were given back.
        """
        undone = 0
        for x in np.asarray(states, dtype=np.int64).tolist():
            for a in np.asarray(actions, dtype=np.int64).tolist():
                if self.patched[x, a] and self.visited[x] and self.likeliest(x, a) == x \
                        and _slot_of(self.src_succ, self.src_prob, x, a, x) < 0:
                    for y in self.experience.slices.copies(x, a, x)[0].tolist():
                        self.experience.seen.forget(y, a)
                        K = self.src_succ.shape[2]
                        self.arrays.succ[y, a, :K] = self.src_succ[y, a]
                        self.arrays.succ[y, a, K:] = 0
                        self.arrays.cont[y, a, K:] = 0.0
                        self.prob[y, a, :K], self.prob[y, a, K:] = self.src_prob[y, a], 0.0
                        self._reread(y, a)
                        self.patched[y, a] = False
                        self._patched_slots[y, a] = 0
                        self.sweeper.push(y)
                    undone += 1
        if undone:
            self.sweeper.run(self.arrays, self.value, self.pinned, self.edges.lists, self.gamma)
        return undone

    def settle(self) -> int:
        """Solve the model to within `tie` of its fixed point (warm-started; returns sweeps).

        Prioritised sweeping keeps the values within gamma * threshold / (1 - gamma) of it,
        which far from the goal is more than the gap between neighbours' values (near
        -1 / (1 - gamma) every action is worth nearly the same), so greedy acting there can go
        round in circles; the agent asks for this when it does (`SeapotConfig.resolve_loops`)."""
        value, sweeps = planning.value_iteration(self.arrays, gamma=self.gamma, tol=self.tie, value0=self.value)
        self.value[:] = value  # in place: the target-value potential reads this array
        self.sweeper.propagated[:] = value
        return sweeps

    def hope(self, states: np.ndarray, a: int, targets: np.ndarray) -> list[int]:
        """Hope that (x, a), which the source saw stay put, now leads to `targets[i]` instead
        (a wall or furniture gone): its staying outcome's share goes there until tried. In
        every task slice the pair stands for. Returns the states hoped (patched pairs, and
        pairs whose likeliest source outcome is not staying put, are left alone)."""
        done = []
        for x, t in zip(np.asarray(states, dtype=np.int64).tolist(), np.asarray(targets, dtype=np.int64).tolist()):
            k = _slot_of(self.src_succ, self.src_prob, x, a, x)
            if t < 0 or k < 0 or self.src_prob[x, a, k] < 0.5 or not self.visited[x]:
                continue
            for y, u in zip(*self.experience.slices.copies(x, a, x)):
                y, u = int(y), int(t - x + u)  # the same pose step in y's slice
                if self.patched[y, a] or self.hoped[y, a]:
                    continue
                self.arrays.succ[y, a, k] = u
                self.edges.add(u, y * self.n_actions + a, k)
                self.hoped[y, a] = True
                self.sweeper.push(y)
            done.append(x)
        if done:
            self.sweeper.run(self.arrays, self.value, self.pinned, self.edges.lists, self.gamma)
        return done

    def unhope(self, s: int, a: int) -> None:
        """(s, a) is not hoped open any more: its source row back, in every slice."""
        self._settle_hope(s, a, still_blocked=True)
        self.sweeper.run(self.arrays, self.value, self.pinned, self.edges.lists, self.gamma)

    def _settle_hope(self, s: int, a: int, still_blocked: bool) -> None:
        for y in self.experience.slices.copies(s, a, s)[0].tolist():
            if not self.hoped[y, a]:
                continue
            self.hoped[y, a] = False
            if still_blocked and not self.patched[y, a]:
                self._unhoped_row(self.arrays.succ, y, a)
                self.sweeper.push(y)

    def _unhoped_row(self, succ: np.ndarray, y: int, a: int) -> None:
        """Put (y, a)'s source successors back in `succ`: a hope changed only those (the
        shares, rewards and ends of its row are the source's throughout)."""
        succ[y, a, :self.src_succ.shape[2]] = self.src_succ[y, a]

    def _arrive(self, t: int, done: bool, delta: float) -> None:
        """Arriving at `t` now ends (or not) and pays `delta` more: re-read every row into it.

        A state where the source's episodes always ended (a hole that is gone) was never acted
        in there: its own rows say nothing, so it becomes new ground.
        """
        self.arrive_done[t], self.arrive_delta[t] = int(done), delta
        A = self.n_actions
        if not done and self.src_done[(self.src_succ == t) & (self.src_prob > 0)].all():
            self.visited[t] = False
            unseen = ~self.patched[t]
            self.arrays.rsa[t, unseen] = np.where(self.new_actions, self.new_ground_value, -np.inf)[unseen]
            self.arrays.cont[t, unseen] = 0.0
            self.sweeper.push(t)
        for pair, _ in list(self.edges.into(t)):
            x, b = divmod(pair, A)
            if not self.patched[x, b] and self.visited[x]:
                self._reread(x, b)
                self.sweeper.push(x)

    def _reread(self, x: int, b: int) -> None:
        """(x, b)'s source row with the arrival effects seen since."""
        succ, p = self.src_succ[x, b], self.src_prob[x, b]
        set_ = self.arrive_done[succ] >= 0
        done = np.where(set_, self.arrive_done[succ] == 1, self.src_done[x, b])
        reward = self.src_reward[x, b] + np.where(set_, self.arrive_delta[succ], 0.0)
        K = succ.size
        self.arrays.cont[x, b, :K] = np.where(done, 0.0, p)
        self.arrays.rsa[x, b] = float((p * reward).sum())

    def _widen(self, k_new: int) -> None:
        """Room for `k_new` outcomes a pair, and two more: each widening copies the model."""
        arr = self.arrays
        pad = ((0, 0), (0, 0), (0, k_new + 2 - arr.succ.shape[2]))
        arr.succ, arr.cont, self.prob = np.pad(arr.succ, pad), np.pad(arr.cont, pad), np.pad(self.prob, pad)

    # ---- acting -----------------------------------------------------------------------------

    def q(self, s: int) -> np.ndarray:
        arr = self.arrays
        return planning.q_state(arr.succ, arr.cont, arr.rsa, self.value, s, self.gamma)

    def greedy(self, s: int, prefer: int, rng: np.random.Generator | None = None) -> int:
        """The greedy action at `s`; `prefer` (the source's action) wins a tie."""
        arr = self.arrays
        a, n_best = _greedy(arr.succ, arr.cont, arr.rsa, self.value, s, self.gamma, prefer, self.tie)
        if n_best <= 1 or rng is None:
            return int(a)
        top = np.flatnonzero(self.q(s) >= self.q(s).max() - 1e-9)
        return int(top[rng.integers(top.size)])

    def greedy_policy(self, prefer: np.ndarray) -> np.ndarray:
        """The greedy action of every state, the preferred one (the source's) on ties; of the
        model without its hopes (`hope`): a wall hoped open and not yet tried is a wall."""
        arrays, value = self.arrays, self.value
        if self.hoped.any():
            succ = arrays.succ.copy()
            for x, b in zip(*np.nonzero(self.hoped)):
                self._unhoped_row(succ, int(x), int(b))
            arrays = planning.PlanningArrays(succ, arrays.cont, arrays.rsa, arrays.order)
            value, _ = planning.value_iteration(arrays, gamma=self.gamma, value0=self.value.copy())
        q = planning.q_values(arrays, value, self.gamma)
        keep = q[np.arange(self.n_states), prefer] >= q.max(axis=1) - self.tie
        return np.where(keep, prefer, q.argmax(axis=1))

    def likeliest(self, s: int, a: int) -> int:
        """The likeliest next state of (s, a) in the model (s itself if it has no row)."""
        row = self.prob[s, a]
        return int(self.arrays.succ[s, a, int(row.argmax())]) if row.max() > 0 else int(s)

    def known(self, s: int, a: int, m: int = 1) -> bool:
        """Whether (s, a) was seen at least m times in the target (`m_new` on new ground)."""
        return self.experience.visits(s, a) >= (m if self.visited[s] else max(m, self.m_new))

    def known_mask(self, states: np.ndarray, m: int = 1) -> np.ndarray:
        """`known` for every action of `states`, shape (len(states), A)."""
        need = np.where(self.visited[states], m, max(m, self.m_new))
        return self.experience.seen.total[states] >= need[:, None]


def auto_m_new(source, miss: float = 0.05) -> int:
    """How many samples make a pair of new ground known, read off the source's noise: the
    fewest m for which the usual outcome (the source's likeliest, probability p, the median
    over its pairs) is missed by all m samples with probability (1 - p)^m <= `miss`. One
    sample taken as the truth where it was a slip makes a way look shut for good: 2 in
    voxelhome's 80/20 houses, 8 on a slippery lake (thirds), 1 where moves are certain."""
    tried = source.tried()
    if not tried.any():
        return 5
    p = float(np.median(source.as_mdp().prob.max(axis=2)[tried]))
    if p >= 1.0 - 1e-9:
        return 1
    return max(1, int(np.ceil(np.log(miss) / np.log(1.0 - p))))


@numba.njit(cache=True)
def _slot_of(succ, prob, s, a, s2):
    """The slot of (s, a)'s source row holding s2 (-1 if the source never saw it)."""
    for k in range(succ.shape[2]):
        if succ[s, a, k] == s2 and prob[s, a, k] > 0:
            return k
    return -1


@numba.njit(cache=True)
def _observe_common(src_succ, src_prob, src_done, src_reward, arrive_done, arrive_delta, visited, hoped,
                    patched, arrived, k_slices, shared, seen_succ, seen_done, count, reward_sum, total,
                    n_slots, m_new, new_ground_value, succ, cont, rsa, prob, patched_slots,
                    e_head, e_nxt, e_pair, e_slot, e_n, heap, pos, key, size, value, propagated, pinned,
                    gamma, threshold, s, a, r, s2, done):
    """`TargetModel._observe` for a transition that needs none of its Python-only steps:
    returns (verdict, edges used, heap size, backups), or (-1, ...) having changed nothing
    when it does (a hoped pair, a first contradiction of a visited pair, a new arrival, or
    an array too small)."""
    v, k = _verdict(src_succ, src_prob, src_done, src_reward, arrive_done, arrive_delta, visited,
                    s, a, r, s2, done)
    if hoped[s, a] or v == 2 or (v == 1 and not patched[s, a] and visited[s]):
        return -1, e_n, size, 0
    # TaskSlices.copies: every slice when the pair is shared and the slice kept
    if k_slices == 1 or s % k_slices != s2 % k_slices or not shared[s // k_slices, a]:
        states = np.array([s], np.int64)
        nexts = np.array([s2], np.int64)
    else:
        states = (s // k_slices) * k_slices + np.arange(k_slices)
        nexts = (s2 // k_slices) * k_slices + np.arange(k_slices)
    patch = v == 1 or v == 3 or patched[s, a] or not visited[s]
    width = seen_succ.shape[2]
    extra = 0
    for i in range(states.shape[0]):  # the slots each copy will hold, before anything changes
        x, n = states[i], n_slots[states[i], a]
        found = False
        for j in range(n):
            if seen_succ[x, a, j] == nexts[i] and seen_done[x, a, j] == done:
                found = True
                break
        if not found:
            if n == width:
                return -1, e_n, size, 0  # the count store must widen
            n += 1
        if patch:
            if n >= 8 or n > succ.shape[2]:
                return -1, e_n, size, 0  # numpy's summation order, or the model must widen
            extra += max(n - patched_slots[x, a], 0)
    if patch and e_n + extra > e_nxt.shape[0]:
        return -1, e_n, size, 0  # the predecessor lists must grow
    for i in range(states.shape[0]):
        _record(seen_succ, seen_done, count, reward_sum, total, n_slots, states[i], a, r, nexts[i], done)
        arrived[nexts[i]] = True
    if patch:
        e_n, size = _patch_rows(states, a, n_slots, total, count, seen_succ, seen_done, reward_sum, visited,
                                m_new, new_ground_value, succ, cont, rsa, prob, patched_slots, patched,
                                succ.shape[1], e_head, e_nxt, e_pair, e_slot, e_n, heap, pos, key, size)
    backups = 0
    if size > 0:
        size, backups = planning._ps_run(succ, cont, rsa, value, propagated, pinned, e_head, e_nxt, e_pair,
                                         e_slot, heap, pos, key, size, gamma, threshold, -1)
    return v, e_n, size, backups


@numba.njit(cache=True)
def _patch_rows(states, a, n_slots, total, count, seen_succ, seen_done, reward_sum, visited, m_new,
                new_ground_value, succ, cont, rsa, prob, patched_slots, patched, n_actions,
                e_head, e_nxt, e_pair, e_slot, e_n, heap, pos, key, size):
    """`TargetModel._patch` for each of `states` (fewer than 8 slots each, so the reward sum
    adds in numpy's order); returns (edges used, heap size)."""
    width = succ.shape[2]
    for i in range(states.shape[0]):
        x = states[i]
        n = n_slots[x, a]
        tot = total[x, a]
        for k in range(n):
            p = count[x, a, k] / tot
            succ[x, a, k] = seen_succ[x, a, k]
            cont[x, a, k] = 0.0 if seen_done[x, a, k] else p
            prob[x, a, k] = p
        for k in range(n, width):
            succ[x, a, k] = 0
            cont[x, a, k] = 0.0
            prob[x, a, k] = 0.0
        acc = 0.0
        for k in range(n):
            acc += reward_sum[x, a, k]
        rsa[x, a] = acc / tot
        if not visited[x] and tot < m_new:  # new ground, not yet known: optimistic
            rsa[x, a] = new_ground_value
            for k in range(width):
                cont[x, a, k] = 0.0
        pair = x * n_actions + a
        for k in range(patched_slots[x, a], n):  # slots only ever grow at the end
            t = seen_succ[x, a, k]
            e_pair[e_n] = pair
            e_slot[e_n] = k
            e_nxt[e_n] = e_head[t]
            e_head[t] = e_n
            e_n += 1
        patched_slots[x, a] = n
        patched[x, a] = True
        size = planning._heap_push(heap, pos, key, size, x, np.inf)
    return e_n, size


@numba.njit(cache=True)
def _greedy(succ, cont, rsa, value, s, gamma, prefer, tie):
    """(action, how many tie for best): `prefer` if within `tie` of the best."""
    q = planning.q_state(succ, cont, rsa, value, s, gamma)
    best = q[0]
    for a in range(1, q.shape[0]):  # q.max() by hand (NaN wins, as there): its compile took
        if q[a] > best or np.isnan(q[a]):  # 0.5 s of the viewer's cold start
            best = q[a]
            if np.isnan(best):
                break
    if q[prefer] >= best - tie:
        return prefer, 1
    first, n = -1, 0
    for a in range(q.shape[0]):
        if q[a] >= best - 1e-9:
            if first < 0:
                first = a
            n += 1
    return first, n


@numba.njit(cache=True)
def _verdict(succ, prob, src_done, src_reward, arrive_done, arrive_delta, visited, s, a, r, s2, done):
    """(verdict, source slot) of (s, a) -> (s2, r, done); see `TargetModel.verdict`."""
    k = -1
    for j in range(succ.shape[2]):
        if succ[s, a, j] == s2 and prob[s, a, j] > 0:
            k = j
            break
    if not visited[s]:
        return 3, -1
    if k < 0:
        return 1, -1
    expect_done, expect_r = src_done[s, a, k], src_reward[s, a, k]
    if arrive_done[s2] >= 0:
        expect_done, expect_r = arrive_done[s2] == 1, expect_r + arrive_delta[s2]
    if done != expect_done or abs(r - expect_r) > 1e-6 * (1.0 + abs(r)):
        return 2, k
    return 0, k
