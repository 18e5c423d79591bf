"""Exploration mechanisms for a sub-space MDP (paper section 3.2, "Sub-space exploration").

SEAPoT explores only inside an extracted sub-space; how it explores is pluggable. Every
explorer works in parent states, chooses actions from A', and gets the same prior: what the
agent's target model predicts (`ExplorerContext`). Four ship here:
- `rmax`: R-MAX on M' (the paper's choice, known threshold m = 1). An untried pair is worth
  what the target model predicts of it (optimism "model") or an upper bound on returns in M'
  (optimism "bound", classic R-MAX). Local goals are worth their potential (Lemma 3.7).
- `qlearning`: tabular Q-learning on M', epsilon-greedy, its table started at the prior.
- `random`: random actions until a local goal is reached; learns nothing (Figure 4's baseline).
- `epsilon_greedy`: the source policy with a random action 10% of the time; learns nothing
  (Figure 4's other baseline).

The contract (what `seapot.transfer` relies on; tests/test_plugin_contracts.py checks it):
`make_explorer(name, sub, ctx)` builds one per sub-space. While the agent is in the closure
it calls `act(state, rng)`, which returns a Python int from A' (`sub.actions`), for every
closure state; after the target model has seen the transition it calls
`observe(s, a, r, s2, done)`; `refresh()` after the model changed under it. When the agent
leaves the closure it asks `settled()` (a bool; an explorer that learns nothing, `learns`
False, is settled at once); one that learns settles within a bounded number of spells.
Then `local_policy()` maps closure states to actions of A' (one that learns has an action
at the change, `sub.state`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np

from seapot import planning
from seapot.exceptions import ConfigError
from seapot.subspace import Subspace, _sorted
from seapot.target_model import TargetModel


class ModelView:
    """The part of the target model an explorer may read, and nothing else.

    Explorers see the model's predictions, counts and source prior through this view: they
    cannot patch, solve or observe (only the agent does, once per step), and a new explorer
    shows by what it asks for here what it depends on. Every name reads the model's current
    arrays (the model reallocates them as successors are met), so the view never goes stale.
    """

    __slots__ = ("_model",)

    def __init__(self, model: TargetModel) -> None:
        object.__setattr__(self, "_model", model)

    def __setattr__(self, name, value):
        raise AttributeError(f"an explorer's view of the target model is read-only ({name!r})")

    # sizes and tolerances
    n_states = property(lambda self: self._model.n_states)
    n_actions = property(lambda self: self._model.n_actions)
    tie = property(lambda self: self._model.tie, doc="values closer than this are a tie")
    m_new = property(lambda self: self._model.m_new, doc="the known threshold on new ground")
    # what the target has shown
    visited = property(lambda self: self._model.visited, doc="(S,) states the source acted in")
    patched = property(lambda self: self._model.patched, doc="(S, A) pairs the target contradicted")
    arrived = property(lambda self: self._model.arrived, doc="(S,) arrival there seen in the target")
    seen = property(lambda self: self._model.experience.seen, doc="outcome counts seen in the target")
    # the model's rows and the source's prior
    arrays = property(lambda self: self._model.arrays, doc="the model's planning arrays (succ, cont, rsa)")
    prob = property(lambda self: self._model.prob, doc="(S, A, K) the model's outcome probabilities")
    src_succ = property(lambda self: self._model.src_succ)
    src_prob = property(lambda self: self._model.src_prob)
    src_done = property(lambda self: self._model.src_done)
    src_reward = property(lambda self: self._model.src_reward)

    def visits(self, state: int, action: int) -> int:
        return self._model.experience.visits(state, action)

    def known(self, state: int, action: int, m: int = 1) -> bool:
        return self._model.known(state, action, m)

    def known_mask(self, states: np.ndarray, m: int = 1) -> np.ndarray:
        return self._model.known_mask(states, m)

    def q(self, state: int) -> np.ndarray:
        return self._model.q(state)

    def greedy(self, state: int, prefer: int, rng: np.random.Generator | None = None) -> int:
        return self._model.greedy(state, prefer, rng)


@dataclass
class ExplorerContext:
    """What every explorer may use: the target model, the source policy and the settings.

    Attributes:
        model: the agent's target model (its rows are the prior of untried pairs), seen
            through a `ModelView` (given a `TargetModel`, the context wraps it).
        source_policy: pi^S, int (S,).
        potential: maps parent states to local-goal potentials.
        optimism: "model" (untried pairs as the model predicts, except what the source wrote
            off, see `optimism`) or "bound" (every untried pair: classic R-MAX).
        bound: the value of an optimistic pair.
        near: the states around the change, where what the source wrote off is looked at again.
        opened: the sub-space was extracted where the sensor saw farther than in the source.
        learned_rows: "model" (a tried pair's row is the target model's, M' grows from its
            predictions and ties go to its greedy action) or "empirical" (only what was seen
            in M', as R-MAX learning T' afresh; ties go to the source policy: the paper's).
        gamma, m, epsilon, alpha: discount, R-MAX's known threshold, the random-action rate of
            the epsilon-greedy explorers, Q-learning's step size.
    """

    model: ModelView
    source_policy: np.ndarray
    potential: Callable[[np.ndarray], np.ndarray]
    optimism: str = "model"
    bound: float = 0.0
    learned_rows: str = "model"
    near: np.ndarray | None = None
    opened: bool = False
    gamma: float = 0.95
    m: int = 1
    epsilon: float = 0.1
    alpha: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.model, ModelView):
            self.model = ModelView(self.model)


class Explorer:
    """The base of every explorer: learns nothing and has no local policy unless it says so."""

    name = "explorer"
    learns = False  # whether it has a local policy to compose, and a stopping rule of its own

    def __init__(self, sub: Subspace, ctx: ExplorerContext) -> None:
        self.sub, self.ctx = sub, ctx
        self.actions = np.asarray(sub.actions, dtype=np.int64)

    def act(self, state: int, rng: np.random.Generator) -> int:
        return int(self.actions[rng.integers(self.actions.size)])

    def observe(self, state: int, action: int, reward: float, next_state: int, done: bool) -> None:
        """One transition inside the sub-space (the target model has already seen it)."""

    def refresh(self) -> None:
        """The target model changed (a change met again, a grown sub-space)."""

    def greedy(self, state: int) -> int | None:
        """The local policy's action at a closure state, or None where it has none."""
        return None

    def known(self, state: int, action: int) -> bool:
        return self.ctx.model.known(state, action, self.ctx.m)

    def settled(self) -> bool:
        """Whether exploring further could still pay (its own stopping rule); learning nothing,
        it stops at the first local goal."""
        return True

    def local_policy(self) -> dict[int, int]:
        """The local policy on the closure: parent state -> action, where it has one."""
        policy = {}
        for s in self.sub.closure.tolist():
            a = self.greedy(s)
            if a is not None:
                policy[s] = a
        return policy


class RMaxExplorer(Explorer):
    """R-MAX on the sub-space MDP M', re-solved whenever what it knows changes."""

    name = "rmax"
    learns = True

    def __init__(self, sub: Subspace, ctx: ExplorerContext) -> None:
        super().__init__(sub, ctx)
        self.q = np.zeros((0, ctx.model.n_actions))
        self._gap, self._pending = np.inf, None  # see `gap`
        self._hopeful = np.zeros((0, ctx.model.n_actions), bool)  # (local, action) valued above the model in the last solve
        self._lut = np.full(ctx.model.n_states, -1, np.int64)  # see `_local_index`
        self._in_closure = np.zeros(ctx.model.n_states, bool)  # grows with the closure
        self._goals, self._goal_values = np.zeros(0, np.int64), np.zeros(0)  # as the last build valued them
        self.refresh()

    def act(self, state: int, rng: np.random.Generator) -> int:
        q = self.q[self.sub.to_local(state)]
        best = q.max()
        prefer = int(self.ctx.source_policy[state])
        if self.ctx.learned_rows == "model":
            prefer = self.ctx.model.greedy(state, prefer)
        if np.isfinite(q[prefer]) and q[prefer] >= best - self.ctx.model.tie:
            return prefer
        top = np.flatnonzero(q >= best - 1e-9)
        return int(top[rng.integers(top.size)])

    def observe(self, state: int, action: int, reward: float, next_state: int, done: bool) -> None:
        """Re-solve M' if this transition changed it: a pair patched or just known, a new state."""
        model = self.ctx.model
        visits = model.visits(state, action)
        if model.patched[state, action] or visits <= (self.ctx.m if model.visited[state] else model.m_new) \
                or self.hopeful(state, action) or self.sub.to_local(next_state) is None or self._goals_moved():
            self.refresh()

    def _goals_moved(self) -> bool:
        """Whether a local goal's potential moved since M' was solved with it: a potential read
        off the target model's values (the default's) falls as the model learns that the way
        on is blocked, and a q solved with the old one keeps the agent walking into the wall."""
        if not self._goals.size:
            return False
        now = self.ctx.potential(self._goals)
        return bool(np.abs(now - self._goal_values).max() > self.ctx.model.tie)

    def hopeful(self, state: int, action: int) -> bool:
        """Whether the last solve valued (state, action) above the model's prediction."""
        i = self.sub.to_local(state)
        return i is not None and i < self._hopeful.shape[0] and bool(self._hopeful[i, action])

    def greedy(self, state: int) -> int | None:
        i = self.sub.to_local(state)
        if i is None or i >= self.q.shape[0] or not np.isfinite(self.q[i].max()):
            return None
        return int(self.q[i].argmax())

    def settled(self) -> bool:
        """No untried pair in the closure could still beat the known detour: optimism adds
        (nearly) nothing to the value where the change was seen."""
        return self.gap <= self.ctx.model.tie

    def local_policy(self) -> dict[int, int]:
        """The solution of the learned M' ("the agent solves this smaller MDP to obtain a local
        policy"): the known pairs and the goals' r + Phi (Lemma 3.7), without optimism. With
        learned rows "empirical" a pair never tried in M' is not in it; a closure state with
        no tried pair has no local action."""
        arrays, value0, _ = self._build()
        rsa = self._plain_rsa.copy()
        if self.ctx.learned_rows == "empirical":
            rsa[~self._known] = -np.inf
        finite = np.isfinite(rsa).any(axis=1)
        rsa[~finite] = -1e9  # no known pair: a dead end, never chosen by a state that has one
        plain = planning.PlanningArrays(arrays.succ, self._plain_cont, rsa, arrays.order)
        value, _ = planning.value_iteration(plain, gamma=self.ctx.gamma, value0=value0)
        q = planning.q_values(plain, value, self.ctx.gamma)
        policy = {}
        for s in self.sub.closure.tolist():
            i = self.sub.to_local(s)
            if i is not None and finite[i]:
                policy[s] = int(q[i].argmax())
        return policy

    def refresh(self) -> None:
        """Build M' from the target model and what was seen, and solve it, with and without
        optimism (the difference at the change is what exploring may still gain)."""
        arrays, value0, hopeful = self._build()
        gamma = self.ctx.gamma
        if self.q.shape[0]:  # warm start from the last solve
            n = min(self.q.shape[0], value0.size)
            closure = np.zeros(value0.size, bool)
            closure[arrays.order] = True
            last = self.q[:n].max(axis=1)
            value0[:n] = np.where(closure[:n] & np.isfinite(last), last, value0[:n])
        value, _ = planning.value_iteration(arrays, gamma=gamma, value0=value0)
        self.q = planning.q_values(arrays, value, gamma)
        centre = self.sub.to_local(self.sub.state)
        if not hopeful.any():
            self._gap, self._pending = 0.0, None
            return
        plain = planning.PlanningArrays(arrays.succ, self._plain_cont, self._plain_rsa, arrays.order)
        # The plain solve is only read by `settled()`, asked when the agent leaves the closure
        # (and never under the paper's rule, which stops at the first local goal): kept until then.
        self._pending = (plain, value0, float(value[centre]), centre)

    @property
    def gap(self) -> float:
        """What optimism adds to the value at the change (solved without it on first ask)."""
        if self._pending is not None:
            plain, value0, optimistic, centre = self._pending
            plain_value, _ = planning.value_iteration(plain, gamma=self.ctx.gamma, value0=value0)
            self._gap, self._pending = float(optimistic - plain_value[centre]), None
        return self._gap

    def _build(self) -> tuple[planning.PlanningArrays, np.ndarray]:
        ctx, sub, model = self.ctx, self.sub, self.ctx.model
        self._admit_successors()
        parent = np.asarray(sub.parent, dtype=np.int64)
        A = model.n_actions
        allowed = np.zeros(A, bool)
        allowed[self.actions] = True
        lut = self._local_index(parent)
        arr = model.arrays
        if self._compiled_rows():  # classic optimism (the paper's): M' in one compiled call
            seen = model.seen
            (succ, cont, rsa, self._plain_cont, self._plain_rsa, hopeful, self._known) = _bound_m_prime(
                parent, arr.succ, arr.cont, arr.rsa, model.visited, ctx.m, model.m_new,
                ctx.learned_rows == "empirical", seen.succ, seen.count, seen.done, seen.total, seen.reward_sum,
                ctx.opened, model.src_succ, model.src_prob, model.patched, allowed, float(ctx.bound), lut)
        else:
            succ_p, cont, rsa = arr.succ[parent].astype(np.int64), arr.cont[parent].copy(), arr.rsa[parent].copy()
            known = self._known = model.known_mask(parent, ctx.m)
            if ctx.learned_rows == "empirical":
                succ_p, cont, rsa = _empirical(model.seen, parent, succ_p.shape[2], known, succ_p, cont, rsa)
            replaced, bonus = optimism(ctx, parent, ~known)
            succ, cont, rsa, self._plain_cont, self._plain_rsa, hopeful = _assemble(
                succ_p, cont, rsa, replaced, bonus, allowed, float(ctx.bound), lut)
        self._hopeful = hopeful  # local indices are stable: M' only grows at the end
        inside = self._in_closure  # the closure only grows, so the mask is kept and extended
        inside[sub.closure] = True
        goal = ~inside[parent]
        value = np.zeros(parent.size)
        value[goal] = ctx.potential(parent[goal]) if goal.any() else 0.0
        self._goals, self._goal_values = parent[goal], value[goal]
        order = np.flatnonzero(~goal).astype(np.int32)
        return planning.PlanningArrays(succ, np.ascontiguousarray(cont), rsa, order), value, hopeful

    def _compiled_rows(self) -> bool:
        """Whether `_bound_m_prime` builds M' as the numpy path would: classic optimism, and
        fewer than 8 slots wherever it sums (numpy sums 8 or more terms pairwise)."""
        ctx, model = self.ctx, self.ctx.model
        return (ctx.optimism == "bound"
                and (ctx.learned_rows != "empirical" or model.seen.succ.shape[2] < 8)
                and (not ctx.opened or model.src_succ.shape[2] < 8))

    def _local_index(self, parent: np.ndarray) -> np.ndarray:
        """Parent state -> local index in M' (-1 outside), kept between builds: M' only grows
        at the end, so the states already indexed keep their entries."""
        self._lut[parent] = np.arange(parent.size)
        return self._lut

    def _admit_successors(self) -> None:
        """Make every next state the model now predicts from the closure part of M' (with
        empirical rows: every next state seen from the closure)."""
        model, sub = self.ctx.model, self.sub
        closure = np.asarray(sub.closure, dtype=np.int64)
        if self.ctx.learned_rows == "empirical":
            seen = model.seen
            succ, weight = seen.succ, seen.count
        else:
            succ, weight = model.arrays.succ, model.prob
        lut = self._local_index(np.asarray(sub.parent, dtype=np.int64))
        for t in _new_successors(closure, self.actions, succ, weight, lut).tolist():
            if sub.to_local(t) is None:  # (always: the look-up table only skips states in M')
                if model.visited[t]:
                    sub.add_state(t, float(self.ctx.potential(np.array([t]))[0]))
                else:  # new ground: explored as part of the closure
                    sub.add_state(t)


@numba.njit(cache=True)
def _new_successors(closure, actions, succ, weight, lut):
    """The next states with weight > 0 from `closure` under `actions` that are not in M' yet
    (`lut` -1), sorted and distinct (what np.unique gave)."""
    found = np.empty(closure.shape[0] * actions.shape[0] * succ.shape[2], np.int64)
    n = 0
    for s in closure:
        for a in actions:
            for k in range(succ.shape[2]):
                if weight[s, a, k] > 0:
                    t = succ[s, a, k]
                    if lut[t] < 0:
                        found[n] = t
                        n += 1
    ordered = _sorted(found, n)
    out = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if m == 0 or ordered[i] != out[m - 1]:
            out[m] = ordered[i]
            m += 1
    return out[:m]


@numba.njit(cache=True)
def _bound_m_prime(parent, a_succ, a_cont, a_rsa, visited, m, m_new, empirical, s_succ, s_count, s_done,
                   s_total, s_reward_sum, opened, src_succ, src_prob, patched, allowed, bound, lut):
    """`RMaxExplorer._build`'s M' under classic optimism ("bound"), in one pass: the model's
    rows of `parent` (with empirical rows, a known pair's as seen in the target: `_empirical`),
    which pairs are known (`TargetModel.known_mask`), the untried ones replaced by the bound
    (and, where the view opened up, the pairs the source saw stay put: `optimism`), then
    `_assemble`. The same numbers as that numpy path (tests/test_paper_variant.py).

    Returns `_assemble`'s (succ, cont, rsa, plain cont, plain rsa, hopeful) and known (L, A).
    """
    L, A, K = parent.shape[0], a_succ.shape[1], a_succ.shape[2]
    n = s_succ.shape[2]
    W = max(K, n) if empirical else K
    succ_p = np.zeros((L, A, W), np.int64)
    cont = np.zeros((L, A, W))
    rsa = np.empty((L, A))
    known = np.empty((L, A), np.bool_)
    replaced = np.empty((L, A), np.bool_)
    for i in range(L):
        s = parent[i]
        need = m if visited[s] else max(m, m_new)
        for a in range(A):
            kn = s_total[s, a] >= need
            known[i, a] = kn
            if empirical and kn:
                t = max(s_total[s, a], 1)
                acc = 0.0
                for k in range(n):
                    succ_p[i, a, k] = s_succ[s, a, k]
                    cont[i, a, k] = 0.0 if s_done[s, a, k] else s_count[s, a, k] / t
                    acc += s_reward_sum[s, a, k]
                rsa[i, a] = acc / t
            else:
                for k in range(K):
                    succ_p[i, a, k] = a_succ[s, a, k]
                    cont[i, a, k] = a_cont[s, a, k]
                rsa[i, a] = a_rsa[s, a]
            rep = not kn
            if opened and not rep and not patched[s, a]:
                stay = 0.0
                for k in range(src_succ.shape[2]):
                    stay += src_prob[s, a, k] if src_succ[s, a, k] == s else 0.0
                stayed = False
                for k in range(n):
                    if s_succ[s, a, k] == s and s_count[s, a, k] > 0:
                        stayed = True
                rep = stay >= 0.5 and not stayed
            replaced[i, a] = rep
    out = _assemble(succ_p, cont, rsa, replaced, np.zeros((L, A)), allowed, bound, lut)
    return out[0], out[1], out[2], out[3], out[4], out[5], known


def optimism(ctx: ExplorerContext, parent: np.ndarray, unknown: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the pairs of `parent` states are valued above the model's prediction.

    Returns (replaced, bonus): pairs `replaced` are worth the bound outright (R-MAX's
    fictitious state); `bonus` (L, A) is added to the expected reward of the others.

    Under classic optimism every untried pair is replaced. Under "model" optimism, what the
    source wrote off is looked at again until the target has tested it, because changes are
    local (furniture that moved leaves a gap where it stood):
    - next to the change (`ctx.near`), an outcome the source saw end badly (a hole): the
      agent may hope the state is live now, so that outcome's share continues at the bound.
      What arriving there paid stays (lava's -100 keeps the agent out); arriving once tests it;
    - where the sensor saw the view open up, a pair the source saw stay put (a wall or
      furniture that may be gone) is replaced, until it stayed put or went somewhere new.
    A slip tests neither.
    """
    m = ctx.model
    succ, p = m.src_succ[parent], m.src_prob[parent]
    bonus = np.zeros(unknown.shape)
    if ctx.optimism == "bound":
        replaced = unknown.copy()
    else:
        done, reward = m.src_done[parent], m.src_reward[parent]
        replaced = np.zeros(unknown.shape, bool)
        near = _member(parent, ctx.near, m.n_states) if ctx.near is not None else np.zeros(parent.size, bool)
        untested_end = (p > 0) & done & (reward < ctx.bound) & ~m.arrived[succ]
        bonus = ctx.gamma * ctx.bound * np.where(untested_end, p, 0.0).sum(axis=2) * near[:, None]
    if ctx.opened:
        stay = np.where(succ == parent[:, None, None], p, 0.0).sum(axis=2) >= 0.5
        seen = m.seen
        stayed = ((seen.succ[parent] == parent[:, None, None]) & (seen.count[parent] > 0)).any(axis=2)
        replaced |= stay & ~stayed & ~m.patched[parent]
    return replaced, bonus


@numba.njit(cache=True)
def _assemble(succ_p, cont, rsa, replaced, bonus, allowed, bound, lut):
    """M' in local indices, with optimism and without (the plain rows), in one pass.

    Actions outside A' are forbidden; an allowed replaced pair is worth the bound outright
    (no continuation); the others get their bonus. Successors outside M' (`lut` -1) only sit
    on padding (real ones were admitted as goals), so their continuation is dropped.

    Returns:
        (succ int32, cont, rsa, plain cont, plain rsa, hopeful: valued above the model).
    """
    L, A, K = succ_p.shape
    succ = np.empty((L, A, K), np.int32)
    cont_o = np.empty((L, A, K))
    plain_cont = np.empty((L, A, K))
    rsa_o = np.empty((L, A))
    plain_rsa = np.empty((L, A))
    hopeful = np.empty((L, A), np.bool_)
    for i in range(L):
        for a in range(A):
            ok = allowed[a]
            r = rsa[i, a] if ok else -np.inf
            rep = replaced[i, a] and ok
            hopeful[i, a] = rep or (bonus[i, a] > 0 and ok)
            plain_rsa[i, a] = r
            rsa_o[i, a] = bound if rep else r + (bonus[i, a] if ok else 0.0)
            for k in range(K):
                t = lut[succ_p[i, a, k]]
                c = cont[i, a, k] if t >= 0 else 0.0
                plain_cont[i, a, k] = c
                cont_o[i, a, k] = 0.0 if rep else c
                succ[i, a, k] = max(t, 0)
    return succ, cont_o, rsa_o, plain_cont, plain_rsa, hopeful


def _member(states: np.ndarray, of: np.ndarray, n_states: int) -> np.ndarray:
    """`np.isin(states, of)` by a look-up table (isin sorts; this runs on every re-solve)."""
    inside = np.zeros(n_states, bool)
    inside[of] = True
    return inside[states]


def _widened(x: np.ndarray, width: int) -> np.ndarray:
    """`x` zero-padded to `width` slots on its last axis (np.pad, without its set-up cost)."""
    if x.shape[2] == width:
        return x
    out = np.zeros(x.shape[:2] + (width,), x.dtype)
    out[:, :, :x.shape[2]] = x
    return out


def _empirical(seen, parent, K, known, succ_p, cont, rsa):
    """Rows of tried pairs as seen in the target only (R-MAX learning T' afresh)."""
    total = np.maximum(seen.total[parent], 1)
    e_rsa = seen.reward_sum[parent].sum(axis=2) / total  # numpy's summation order, kept
    succ_o, cont_o = _empirical_rows(seen.succ, seen.count, seen.done, total, parent, known,
                                     succ_p, cont)
    return succ_o, cont_o, np.where(known, e_rsa, rsa)


@numba.njit(cache=True)
def _empirical_rows(s_succ, s_count, s_done, total, parent, known, succ_p, cont):
    """Successors and continuations of `_empirical`, max(K, n) slots wide: a known pair's
    outcomes as seen (count / total, 0 where the outcome ended the episode), the others'
    rows as given (zero-padded)."""
    L, A, K = succ_p.shape
    n = s_succ.shape[2]
    W = max(K, n)
    succ_o = np.zeros((L, A, W), np.int64)
    cont_o = np.zeros((L, A, W))
    for i in range(L):
        s = parent[i]
        for a in range(A):
            if known[i, a]:
                for k in range(n):
                    succ_o[i, a, k] = s_succ[s, a, k]
                    cont_o[i, a, k] = 0.0 if s_done[s, a, k] else s_count[s, a, k] / total[i, a]
            else:
                for k in range(K):
                    succ_o[i, a, k] = succ_p[i, a, k]
                    cont_o[i, a, k] = cont[i, a, k]
    return succ_o, cont_o


class QLearningExplorer(Explorer):
    """Epsilon-greedy tabular Q-learning on M', its table started at the target model's Q."""

    name = "qlearning"
    learns = True

    def __init__(self, sub: Subspace, ctx: ExplorerContext) -> None:
        super().__init__(sub, ctx)
        self.table: dict[int, np.ndarray] = {}  # parent state -> Q over A'; kept as M' grows
        self.tried: set[tuple[int, int]] = set()

    def _row(self, s: int) -> np.ndarray:
        row = self.table.get(s)
        if row is None:
            q = self.ctx.model.q(s)
            replaced, bonus = optimism(self.ctx, np.array([s]), np.ones((1, q.size), bool))
            prior = np.where(replaced[0], self.ctx.bound, q + bonus[0])[self.actions]
            row = self.table[s] = np.where(np.isfinite(prior), prior, self.ctx.bound)
        return row

    def act(self, state: int, rng: np.random.Generator) -> int:
        if rng.random() < self.ctx.epsilon:
            return super().act(state, rng)
        q = self._row(state)
        top = np.flatnonzero(q >= q.max() - 1e-12)
        return int(self.actions[top[rng.integers(top.size)]])

    def observe(self, state: int, action: int, reward: float, next_state: int, done: bool) -> None:
        j = int(np.flatnonzero(self.actions == action)[0])
        if done:
            target = reward
        elif next_state in self.sub:
            target = reward + self.ctx.gamma * self._row(next_state).max()
        else:  # a local goal: its potential (Lemma 3.7)
            target = reward + self.ctx.gamma * float(self.ctx.potential(np.array([next_state]))[0])
        q = self._row(state)
        q[j] += self.ctx.alpha * (target - q[j])
        self.tried.add((state, action))

    def greedy(self, state: int) -> int | None:
        if state not in self.table:
            return None
        return int(self.actions[self.table[state].argmax()])

    def known(self, state: int, action: int) -> bool:
        return (state, action) in self.tried

    def settled(self) -> bool:
        """Every closure state it acted in has tried its greedy action."""
        return all(self.known(s, self.greedy(s)) for s in self.table if s in self.sub)


class RandomExplorer(Explorer):
    """Random actions from A' until a local goal is reached; nothing is learned."""

    name = "random"


class EpsilonGreedyExplorer(Explorer):
    """The source policy, with a random action from A' with probability epsilon."""

    name = "epsilon_greedy"

    def act(self, state: int, rng: np.random.Generator) -> int:
        if rng.random() < self.ctx.epsilon:
            return super().act(state, rng)
        return int(self.ctx.source_policy[state])


EXPLORERS = {c.name: c for c in (RMaxExplorer, QLearningExplorer, RandomExplorer, EpsilonGreedyExplorer)}


def make_explorer(name: str, sub: Subspace, ctx: ExplorerContext) -> Explorer:
    """An explorer by name for sub-space `sub`.

    Raises:
        ConfigError: for an unknown name, listing the known ones.
    """
    try:
        cls = EXPLORERS[name]
    except KeyError:
        raise ConfigError(f"unknown explorer {name!r}; explorers: {', '.join(EXPLORERS)}") from None
    return cls(sub, ctx)
