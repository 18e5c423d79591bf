"""Value iteration kernels: full solves, Q-values, and prioritised sweeping for R-MAX replanning.

Why numba: a Bellman backup over the padded (S, A, K) layout is a gather of K values per pair,
and the two things that make planning fast here are not vectorisable in numpy. Gauss-Seidel
(each backup sees the values already updated in the same sweep), in an order that starts at
the states where value comes from and moves backwards, needs a few times fewer sweeps than
Jacobi. Prioritised sweeping (Moore and Atkeson) touches only the states whose value a new
piece of model changes, which is what keeps R-MAX replanning in milliseconds on a 63,000-state
house where a global re-solve takes a tenth of a second or more.

The kernels read `PlanningArrays`: successors `succ` (S, A, K), continuation probabilities
`cont` (T(s, a, s') on transitions that do not end the episode, 0 on padding) and expected
rewards `rsa` (S, A). Q(s, a) = rsa[s, a] + gamma * sum_k cont[s, a, k] * V[succ[s, a, k]].
R-MAX's fictitious state fits this form with no branch: an unknown pair has rsa = V_max and no
continuation, a forbidden pair has rsa = -inf. States left out of `order` are never backed
up: their value is pinned (terminal states, goals of a sub-space MDP).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from seapot.exceptions import ConfigError

NO_ACTION_VALUE = 0.0  # the value of a state where every action is forbidden: it acts as terminal


@dataclass
class PlanningArrays:
    """What a Bellman backup reads: succ (S, A, K) int32, cont (S, A, K), rsa (S, A), order."""

    succ: np.ndarray
    cont: np.ndarray
    rsa: np.ndarray
    order: np.ndarray  # int32 states to back up, value sources first; the others are pinned

    @classmethod
    def from_mdp(cls, mdp, order: np.ndarray | None = None) -> PlanningArrays:
        """From a `seapot.mdp.TabularMDP`; the order defaults to `backward_order`."""
        succ = np.ascontiguousarray(mdp.next_state, dtype=np.int32)
        cont = np.ascontiguousarray(mdp.continuation())
        rsa = np.ascontiguousarray(mdp.expected_reward())
        if order is None:
            order = backward_order(succ, cont)
        return cls(succ, cont, rsa, np.ascontiguousarray(order, dtype=np.int32))

    @property
    def n_states(self) -> int:
        return self.succ.shape[0]

    def layout(self) -> TopologicalLayout:
        """The arrays reordered for a topological Gauss-Seidel solve (see `TopologicalLayout`)."""
        return TopologicalLayout.build(self)

    @property
    def nbytes_per_sweep(self) -> int:
        """Bytes one full sweep reads (model arrays plus the value vector)."""
        return self.succ.nbytes + self.cont.nbytes + self.rsa.nbytes + 8 * self.n_states


def value_iteration(
    arrays: PlanningArrays,
    gamma: float = 0.95,
    tol: float = 1e-6,
    value0: np.ndarray | None = None,
    max_sweeps: int = 100_000,
    method: str = "gauss-seidel",
) -> tuple[np.ndarray, int]:
    """Solve V = max_a Q(., a) to within `tol` of the fixed point in max norm.

    "gauss-seidel" is topological Gauss-Seidel (see `TopologicalLayout`), the fast one;
    "jacobi" is the textbook synchronous sweep in `arrays.order`, kept as a reference. Both
    are gamma-contractions, so stopping when a sweep changes no value by more than
    tol * (1 - gamma) / gamma bounds the remaining error by tol.

    Args:
        arrays: the model in planning layout.
        gamma: discount in [0, 1).
        tol: max-norm error bound on the result.
        value0: warm start; pinned states (not in `order`) keep its values. Default: a lower
            bound on every value (see `lower_bound`).
        max_sweeps: a safety limit.
        method: "gauss-seidel" or "jacobi".

    Returns:
        (value, number of sweeps; for Gauss-Seidel, backups divided by the number of states,
        rounded up, as blocks take different numbers of sweeps).
    """
    if not 0.0 <= gamma < 1.0:
        raise ConfigError(f"gamma must be in [0, 1), got {gamma}")
    if tol <= 0:
        raise ConfigError(f"tol must be positive, got {tol}")
    n = arrays.n_states
    if value0 is None:
        value = np.full(n, lower_bound(arrays.rsa, gamma))
    else:
        value = np.array(value0, dtype=np.float64, copy=True)
    if value.shape != (n,):
        raise ConfigError(f"value0 must have shape ({n},), got {value.shape}")
    if method == "gauss-seidel":
        layout = arrays.layout()
        sweeps = layout.solve(value, gamma, tol, max_sweeps)
    elif method == "jacobi":
        thresh = tol * (1.0 - gamma) / gamma if gamma > 0 else np.inf
        sweeps = _jacobi(arrays.succ, arrays.cont, arrays.rsa, value, arrays.order,
                         gamma, thresh, max_sweeps)
    else:
        raise ConfigError(f"unknown method {method!r}; use 'gauss-seidel' or 'jacobi'")
    return value, sweeps


class TopologicalLayout:
    """A model renumbered so that a Gauss-Seidel solve streams through memory once per block.

    Topological value iteration (Dai and Goldsmith): the states to back up are split into
    strongly connected components, solved one after the other from the sinks upwards, so each
    block sees final values downstream and is solved once. Inside a block the states run in
    `order` (value sources first), and the arrays are permuted into that order, which turns the
    gathers of a sweep into nearly sequential reads. A block that no value can leave or enter
    (a closed recurrent set, such as the headings of a wall cell) converges only at rate gamma
    however it is ordered; there Jacobi sweeps with MacQueen's bounds give the exact limit as
    soon as the per-sweep change is uniform, usually in a handful of sweeps.

    Each block is solved to tol * (1 - gamma), so that errors passed down a chain of blocks sum
    to at most tol.
    """

    def __init__(self, perm, succ, cont, rsa, block_ptr, closed, n_active) -> None:
        self.perm, self.succ, self.cont, self.rsa = perm, succ, cont, rsa
        self.block_ptr, self.closed, self.n_active = block_ptr, closed, n_active

    @classmethod
    def build(cls, arrays: PlanningArrays) -> TopologicalLayout:
        return cls(*_layout(arrays.succ, arrays.cont, arrays.rsa, arrays.order))

    @property
    def n_blocks(self) -> int:
        return self.block_ptr.shape[0] - 1

    def solve(self, value: np.ndarray, gamma: float, tol: float, max_sweeps: int) -> int:
        """Solve in place (value indexed by original state); returns full-sweep equivalents."""
        if self.n_active == 0:
            return 0
        v = value[self.perm]
        tol_block = tol * (1.0 - gamma)
        thresh = tol_block * (1.0 - gamma) / gamma if gamma > 0 else np.inf
        buf = np.empty(int(np.diff(self.block_ptr).max()))
        backups = _solve_blocks(self.succ, self.cont, self.rsa, v, self.block_ptr, self.closed,
                                gamma, thresh, tol_block, max_sweeps, buf)
        value[self.perm] = v
        return int(-(-backups // self.n_active))


@numba.njit(cache=True)
def _layout(succ, cont, rsa, order):
    """The pieces of a `TopologicalLayout`, in one compiled call (it is built on every solve,
    and sub-space MDPs are solved often): active states sorted by (component, rank in
    `order`), pinned states after them, the permuted model, block starts, closed blocks."""
    s_count = succ.shape[0]
    n_active = order.shape[0]
    active = np.zeros(s_count, np.bool_)
    rank = np.empty(s_count, np.int64)
    for i in range(n_active):
        active[order[i]] = True
        rank[order[i]] = i
    comp, n_comp = _scc(succ, cont, active)
    # Active states by (component, rank in `order`): walking `order` (rank order) into one
    # bucket per component is that lexsort without a sort (numba's argsort alone took 3 s
    # to compile, on the viewer's cold start).
    start = np.zeros(n_comp + 1, np.int64)
    for i in range(n_active):
        start[comp[order[i]] + 1] += 1
    for c in range(n_comp):
        start[c + 1] += start[c]
    act = np.empty(n_active, np.int64)
    for i in range(n_active):
        c = comp[order[i]]
        act[start[c]] = order[i]
        start[c] += 1
    perm = np.empty(s_count, np.int64)
    for i in range(n_active):  # a loop, not `perm[:n_active] = act`: a slice assignment's
        perm[i] = act[i]       # shape-mismatch error message took 2.3 s to compile
    j = n_active
    for s in range(s_count):
        if not active[s]:
            perm[j] = s
            j += 1
    succ_p, cont_p, rsa_p = _permute(succ, cont, rsa, perm)
    ptr = np.empty(n_active + 2, np.int64)
    n_blocks = 0
    ptr[0] = 0
    for i in range(1, n_active):
        if comp[act[i]] != comp[act[i - 1]]:
            n_blocks += 1
            ptr[n_blocks] = i
    n_blocks += 1
    ptr[n_blocks] = n_active
    block_ptr = ptr[:n_blocks + 1].copy()
    closed = _closed_blocks(succ_p, cont_p, rsa_p, block_ptr)
    return perm, succ_p, cont_p, rsa_p, block_ptr, closed, n_active


@numba.njit(cache=True)
def _scc(succ, cont, active):
    """Tarjan's strongly connected components, iteratively; numbered sinks first."""
    s_count, a_count, k_count = succ.shape
    deg = a_count * k_count
    index = np.full(s_count, -1, np.int64)
    low = np.zeros(s_count, np.int64)
    on_stack = np.zeros(s_count, np.bool_)
    stack = np.empty(s_count, np.int64)
    call_node = np.empty(s_count, np.int64)
    call_edge = np.empty(s_count, np.int64)
    comp = np.full(s_count, -1, np.int64)
    n_comp = 0
    counter = 0
    sp = 0
    for root in range(s_count):
        if not active[root] or index[root] >= 0:
            continue
        index[root] = counter
        low[root] = counter
        counter += 1
        stack[sp] = root
        sp += 1
        on_stack[root] = True
        call_node[0] = root
        call_edge[0] = 0
        depth = 1
        while depth > 0:
            v = call_node[depth - 1]
            e = call_edge[depth - 1]
            if e < deg:
                call_edge[depth - 1] = e + 1
                a = e // k_count
                k = e % k_count
                if cont[v, a, k] <= 0.0:
                    continue
                w = succ[v, a, k]
                if not active[w]:
                    continue
                if index[w] < 0:
                    index[w] = counter
                    low[w] = counter
                    counter += 1
                    stack[sp] = w
                    sp += 1
                    on_stack[w] = True
                    call_node[depth] = w
                    call_edge[depth] = 0
                    depth += 1
                elif on_stack[w] and index[w] < low[v]:
                    low[v] = index[w]
            else:
                depth -= 1
                if low[v] == index[v]:
                    while True:
                        sp -= 1
                        w = stack[sp]
                        on_stack[w] = False
                        comp[w] = n_comp
                        if w == v:
                            break
                    n_comp += 1
                if depth > 0:
                    u = call_node[depth - 1]
                    if low[v] < low[u]:
                        low[u] = low[v]
    return comp, n_comp


@numba.njit(cache=True)
def _permute(succ, cont, rsa, perm):
    """The model with state i renamed to the position of i in `perm`."""
    s_count, a_count, k_count = succ.shape
    inv = np.empty(s_count, np.int32)
    for i in range(s_count):
        inv[perm[i]] = i
    succ_p = np.empty_like(succ)
    cont_p = np.empty_like(cont)
    rsa_p = np.empty_like(rsa)
    for i in range(s_count):
        s = perm[i]
        for a in range(a_count):
            rsa_p[i, a] = rsa[s, a]
            for k in range(k_count):
                succ_p[i, a, k] = inv[succ[s, a, k]]
                cont_p[i, a, k] = cont[s, a, k]
    return succ_p, cont_p, rsa_p


@numba.njit(cache=True)
def _closed_blocks(succ, cont, rsa, block_ptr):
    """A block is closed when every allowed pair keeps all its mass inside the block (and
    every state has an allowed pair: a state without one is a fixed value, not a cycle)."""
    n_blocks = block_ptr.shape[0] - 1
    closed = np.ones(n_blocks, np.bool_)
    for b in range(n_blocks):
        lo = block_ptr[b]
        hi = block_ptr[b + 1]
        for s in range(lo, hi):
            allowed = 0
            for a in range(succ.shape[1]):
                if rsa[s, a] == -np.inf:
                    continue
                allowed += 1
                mass = 0.0
                for k in range(succ.shape[2]):
                    c = cont[s, a, k]
                    if c > 0.0:
                        t = succ[s, a, k]
                        if t < lo or t >= hi:
                            closed[b] = False
                        mass += c
                if mass < 1.0 - 1e-12:
                    closed[b] = False
            if allowed == 0:  # no action: a fixed value (NO_ACTION_VALUE), a source, not a cycle
                closed[b] = False
            if not closed[b]:
                break
    return closed


@numba.njit(cache=True)
def _solve_blocks(succ, cont, rsa, value, block_ptr, closed, gamma, thresh, tol_block,
                  max_sweeps, buf):
    backups = 0
    ratio = gamma / (1.0 - gamma)
    for b in range(block_ptr.shape[0] - 1):
        lo = block_ptr[b]
        hi = block_ptr[b + 1]
        if closed[b]:
            # Jacobi; MacQueen: V* lies within V_n + ratio * [min dV, max dV].
            for sweep in range(max_sweeps):
                for s in range(lo, hi):
                    buf[s - lo] = _backup(succ, cont, rsa, value, s, gamma)
                d_min = np.inf
                d_max = -np.inf
                for s in range(lo, hi):
                    d = buf[s - lo] - value[s]
                    d_min = min(d_min, d)
                    d_max = max(d_max, d)
                    value[s] = buf[s - lo]
                backups += hi - lo
                if ratio * (d_max - d_min) <= 2.0 * tol_block:
                    shift = 0.5 * ratio * (d_max + d_min)
                    for s in range(lo, hi):
                        value[s] += shift
                    break
        else:
            for sweep in range(max_sweeps):
                delta = 0.0
                for s in range(lo, hi):
                    v = _backup(succ, cont, rsa, value, s, gamma)
                    d = abs(v - value[s])
                    if d > delta:
                        delta = d
                    value[s] = v
                backups += hi - lo
                if delta <= thresh:
                    break
    return backups


def lower_bound(rsa: np.ndarray, gamma: float) -> float:
    """A value no state can fall below: the worst reward forever (or 0, ending at once).

    Starting value iteration from below matters for Gauss-Seidel: from 0 in a task that costs
    -1 a step, states on a cycle keep borrowing each other's stale, too-high values and the
    error only shrinks by gamma a sweep; from below, the max picks the fresh, higher values
    of the states already updated in the sweep.
    """
    finite = rsa[np.isfinite(rsa)]
    worst = min(0.0, float(finite.min())) if finite.size else 0.0
    return worst / (1.0 - gamma)


def q_values(arrays: PlanningArrays, value: np.ndarray, gamma: float) -> np.ndarray:
    """Q(s, a) for every pair, shape (S, A)."""
    return _q_all(arrays.succ, arrays.cont, arrays.rsa, value, gamma)


def backward_order(succ: np.ndarray, cont: np.ndarray) -> np.ndarray:
    """States in breadth-first order backwards from where value comes from.

    The sources are states with a pair whose continuation mass is below 1: a transition that
    ends the episode, or an R-MAX pair that leads to the fictitious state. Gauss-Seidel in this
    order carries their value outwards in one sweep. States that reach no source come last.
    """
    rev_ptr, rev_src, sources = _reverse_graph(succ, cont)
    return _bfs(rev_ptr, rev_src, sources, succ.shape[0])


@numba.njit(cache=True)
def _reverse_graph(succ, cont):
    """Predecessor lists as CSR (counting sort), and the value sources."""
    s_count, a_count, k_count = succ.shape
    rev_ptr = np.zeros(s_count + 1, np.int64)
    is_source = np.zeros(s_count, np.bool_)
    for s in range(s_count):
        for a in range(a_count):
            mass = 0.0
            for k in range(k_count):
                c = cont[s, a, k]
                if c > 0.0:
                    rev_ptr[succ[s, a, k] + 1] += 1
                    mass += c
            if mass < 1.0 - 1e-9:
                is_source[s] = True
    for s in range(s_count):
        rev_ptr[s + 1] += rev_ptr[s]
    fill = rev_ptr[:-1].copy()
    rev_src = np.empty(rev_ptr[s_count], np.int32)
    for s in range(s_count):
        for a in range(a_count):
            for k in range(k_count):
                if cont[s, a, k] > 0.0:
                    t = succ[s, a, k]
                    rev_src[fill[t]] = s
                    fill[t] += 1
    return rev_ptr, rev_src, np.flatnonzero(is_source).astype(np.int32)


@numba.njit(cache=True)
def _bfs(rev_ptr, rev_src, sources, n):
    order = np.empty(n, np.int32)
    seen = np.zeros(n, np.bool_)
    head = 0
    tail = 0
    for s in sources:
        if not seen[s]:
            seen[s] = True
            order[tail] = s
            tail += 1
    while head < tail:
        s = order[head]
        head += 1
        for e in range(rev_ptr[s], rev_ptr[s + 1]):
            p = rev_src[e]
            if not seen[p]:
                seen[p] = True
                order[tail] = p
                tail += 1
    for s in range(n):
        if not seen[s]:
            order[tail] = s
            tail += 1
    return order


@numba.njit(cache=True, inline="always")
def _backup(succ, cont, rsa, value, s, gamma):
    best = -np.inf
    for a in range(succ.shape[1]):
        acc = 0.0
        for k in range(succ.shape[2]):
            acc += cont[s, a, k] * value[succ[s, a, k]]
        q = rsa[s, a] + gamma * acc
        if q > best:
            best = q
    if best == -np.inf:
        best = NO_ACTION_VALUE
    return best


@numba.njit(cache=True)
def _jacobi(succ, cont, rsa, value, order, gamma, thresh, max_sweeps):
    new = value.copy()
    for sweep in range(1, max_sweeps + 1):
        delta = 0.0
        for i in range(order.shape[0]):
            s = order[i]
            v = _backup(succ, cont, rsa, value, s, gamma)
            d = abs(v - value[s])
            if d > delta:
                delta = d
            new[s] = v
        value[:] = new
        if delta <= thresh:
            return sweep
    return max_sweeps


@numba.njit(cache=True)
def _q_all(succ, cont, rsa, value, gamma):
    s_count, a_count, k_count = succ.shape
    q = np.empty((s_count, a_count))
    for s in range(s_count):
        for a in range(a_count):
            acc = 0.0
            for k in range(k_count):
                acc += cont[s, a, k] * value[succ[s, a, k]]
            q[s, a] = rsa[s, a] + gamma * acc
    return q


@numba.njit(cache=True)
def q_state(succ, cont, rsa, value, s, gamma):
    """Q(s, .) for one state, shape (A,): what acting greedily needs per step."""
    a_count = succ.shape[1]
    q = np.empty(a_count)
    for a in range(a_count):
        acc = 0.0
        for k in range(succ.shape[2]):
            acc += cont[s, a, k] * value[succ[s, a, k]]
        q[a] = rsa[s, a] + gamma * acc
    return q


# ---- prioritised sweeping ---------------------------------------------------------------


class PrioritizedSweeper:
    """Local replanning: back up only states whose value a model change can move.

    A max-heap of states keyed by the estimated size of their pending change. Popping a state
    backs it up; when its value has drifted more than `threshold` from the value its
    predecessors last saw, all its predecessors are queued with priority
    gamma * T(p, b, s) * drift. So every state's Bellman residual stays below about
    gamma * threshold, and the values stay within gamma * threshold / (1 - gamma) of the fixed
    point of the current model. The queue persists between calls, so a call with a `budget`
    that runs out leaves the rest for the next one.

    Predecessors come as linked lists over edges (heads per state; per edge the next edge, the
    flat pair index s * A + a and the successor slot k), as `seapot.model.TabularModel` keeps
    them.
    """

    def __init__(self, n_states: int, value: np.ndarray, threshold: float = 1e-4) -> None:
        if threshold <= 0:
            raise ConfigError(f"sweep threshold must be positive, got {threshold}")
        self.threshold = float(threshold)
        self.heap = np.zeros(n_states, np.int32)
        self.pos = np.full(n_states, -1, np.int32)
        self.key = np.zeros(n_states)  # key[i]: the priority of heap[i]
        self.size = 0
        self.propagated = np.array(value, dtype=np.float64, copy=True)  # what predecessors saw
        self.backups = 0  # total, for reports

    def push(self, s: int, priority: float = np.inf) -> None:
        """Queue state `s` (default: first, as its own model just changed)."""
        self.size = _heap_push(self.heap, self.pos, self.key, self.size, s, priority)

    def run(
        self,
        arrays: PlanningArrays,
        value: np.ndarray,
        pinned: np.ndarray,
        preds: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        gamma: float,
        budget: int = -1,
    ) -> int:
        """Process the queue until it is empty (or `budget` backups); returns backups done."""
        head, nxt, sa, slot = preds
        self.size, done = _ps_run(
            arrays.succ, arrays.cont, arrays.rsa, value, self.propagated, pinned,
            head, nxt, sa, slot, self.heap, self.pos, self.key, self.size,
            gamma, self.threshold, budget,
        )
        self.backups += done
        return done


# The heap keeps each entry's key beside it (key[i] is the priority of heap[i]), so a sift
# compares keys in one array instead of looking each state's priority up elsewhere; the
# comparisons, and so the order states are popped in, ties included, are those of the plain
# binary heap.


@numba.njit(cache=True)
def _sift_up(heap, pos, key, i):
    s = heap[i]
    p = key[i]
    while i > 0:
        parent = (i - 1) // 2
        if key[parent] >= p:
            break
        t = heap[parent]
        heap[i] = t
        key[i] = key[parent]
        pos[t] = i
        i = parent
    heap[i] = s
    key[i] = p
    pos[s] = i


@numba.njit(cache=True)
def _sift_down(heap, pos, key, i, size):
    """Floyd's sift-down: the hole walks the larger-child path to the bottom (one comparison
    a level instead of two), then the element climbs back over the keys <= its own. It lands
    where the textbook sift-down stops (above the first child on that path whose key is <=
    its own), so the heap, and the pop order with ties, are the same."""
    s = heap[i]
    p = key[i]
    top = i
    half = size // 2  # the positions that have a child
    while i < half:
        child = 2 * i + 1
        kc = key[child]
        if child + 1 < size:
            k2 = key[child + 1]
            if k2 > kc:
                child += 1
                kc = k2
        t = heap[child]
        heap[i] = t
        key[i] = kc
        pos[t] = i
        i = child
    while i > top:
        parent = (i - 1) // 2
        if key[parent] > p:
            break
        t = heap[parent]
        heap[i] = t
        key[i] = key[parent]
        pos[t] = i
        i = parent
    heap[i] = s
    key[i] = p
    pos[s] = i


@numba.njit(cache=True)
def _heap_push(heap, pos, key, size, s, p):
    i = pos[s]
    if i >= 0:
        if p > key[i]:
            key[i] = p
            _sift_up(heap, pos, key, i)
        return size
    heap[size] = s
    key[size] = p
    pos[s] = size
    _sift_up(heap, pos, key, size)
    return size + 1


@numba.njit(cache=True)
def _heap_pop(heap, pos, key, size):
    s = heap[0]
    pos[s] = -1
    size -= 1
    if size > 0:
        t = heap[size]
        heap[0] = t
        key[0] = key[size]
        pos[t] = 0
        _sift_down(heap, pos, key, 0, size)
    return s, size


@numba.njit(cache=True)
def _ps_run(succ, cont, rsa, value, propagated, pinned, head, nxt, sa, slot,
            heap, pos, key, size, gamma, threshold, budget):
    a_count = succ.shape[1]
    done = 0
    while size > 0 and done != budget:
        s, size = _heap_pop(heap, pos, key, size)
        if pinned[s]:
            continue
        v = _backup(succ, cont, rsa, value, s, gamma)
        value[s] = v
        done += 1
        drift = abs(v - propagated[s])
        if drift > threshold:
            propagated[s] = v
            e = head[s]
            while e >= 0:
                pair = sa[e]
                p = pair // a_count
                c = cont[p, pair - p * a_count, slot[e]]
                if c > 0.0 and not pinned[p]:
                    size = _heap_push(heap, pos, key, size, p, gamma * c * drift)
                e = nxt[e]
    return size, done
