"""Value iteration and prioritised sweeping agree with a plain reference solver."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from seapot import planning
from seapot.exceptions import ConfigError
from seapot.mdp import TabularMDP, evaluate_policy, solve


def reference_vi(P, n_states, n_actions, gamma, tol=1e-13):
    """The textbook loop over gymnasium's P[s][a] list, run far past the tested accuracy."""
    v = [0.0] * n_states
    while True:
        delta, new = 0.0, []
        for s in range(n_states):
            best = max(sum(p * (r + (0.0 if done else gamma * v[s2])) for p, s2, r, done in P[s][a])
                       for a in range(n_actions))
            delta = max(delta, abs(best - v[s]))
            new.append(best)
        v = new
        if delta < tol:
            return np.array(v)


def random_mdp(rng, n_states=300, n_actions=4, k=3, p_done=0.02, self_loops=True):
    nxt = rng.integers(n_states, size=(n_states, n_actions, k))
    if self_loops:
        nxt[:, :, 0] = np.arange(n_states)[:, None]
    prob = rng.dirichlet(np.ones(k), size=(n_states, n_actions))
    reward = rng.normal(size=(n_states, n_actions, k))
    done = rng.random((n_states, n_actions, k)) < p_done
    return TabularMDP(nxt, prob, reward, done)


@pytest.mark.parametrize("map_name", ["4x4", "8x8"])
@pytest.mark.parametrize("slippery", [True, False])
@pytest.mark.parametrize("gamma", [0.95, 0.99])
def test_frozenlake_matches_reference(map_name, slippery, gamma):
    env = gym.make("FrozenLake-v1", map_name=map_name, is_slippery=slippery)
    mdp = TabularMDP.from_gymnasium_env(env)
    ref = reference_vi(env.unwrapped.P, mdp.n_states, mdp.n_actions, gamma)
    sol = solve(mdp, gamma=gamma, tol=1e-6)
    assert np.abs(sol.value - ref).max() <= 1e-6
    assert ref.max() > 0.1  # the goal is worth something: the comparison is not all zeros
    jac, _ = planning.value_iteration(planning.PlanningArrays.from_mdp(mdp), gamma=gamma,
                                      tol=1e-6, method="jacobi")
    assert np.abs(jac - ref).max() <= 1e-6


def test_q_and_policy_are_consistent():
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True)
    sol = solve(TabularMDP.from_gymnasium_env(env))
    s = np.arange(64)
    assert np.allclose(sol.q.max(axis=1), sol.value, atol=1e-6)
    assert np.array_equal(sol.q[s, sol.policy], sol.q.max(axis=1))


def test_frozenlake_gymnasium_p_is_merged_and_normalised():
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    mdp = TabularMDP.from_gymnasium_env(env)
    assert np.allclose(mdp.prob.sum(axis=2), 1.0)
    # state 0, action 0 (left): the two wall bumps back into 0 are one outcome of 2/3
    s2, p = mdp.next_state[0, 0], mdp.prob[0, 0]
    assert np.isclose(p[s2 == 0].sum(), 2 / 3) and (s2[p > 0] == 0).sum() == 1


@pytest.mark.parametrize("seed", range(6))
def test_random_mdps_topological_matches_jacobi(seed):
    rng = np.random.default_rng(seed)
    mdp = random_mdp(rng, self_loops=seed % 2 == 0, p_done=[0.0, 0.02, 0.2][seed % 3])
    arrays = planning.PlanningArrays.from_mdp(mdp)
    ref, _ = planning.value_iteration(arrays, gamma=0.9, tol=1e-11, method="jacobi")
    gs, _ = planning.value_iteration(arrays, gamma=0.9, tol=1e-6)
    assert np.abs(gs - ref).max() <= 1e-6


def test_closed_blocks_are_solved_by_bounds():
    # A closed, well-mixing set (no termination, nothing leaves it) and a chain falling into
    # it: Jacobi needs ~500 sweeps at gamma 0.95; MacQueen's bounds finish in a few.
    rng = np.random.default_rng(5)
    n, ring = 40, 20
    nxt = rng.integers(ring, size=(n, 2, 3))
    prob = rng.dirichlet(np.ones(3), size=(n, 2))
    reward = rng.normal(-1.0, 0.3, size=(n, 2, 3))
    for s in range(ring, n):  # chain: s -> s - 1, ending in the closed set
        nxt[s] = s - 1
        prob[s] = [1.0, 0.0, 0.0]
    mdp = TabularMDP(nxt, prob, reward, np.zeros_like(prob, bool))
    arrays = planning.PlanningArrays.from_mdp(mdp)
    layout = arrays.layout()
    assert layout.closed.sum() == 1 and np.diff(layout.block_ptr)[layout.closed][0] == ring
    ref, jacobi_sweeps = planning.value_iteration(arrays, gamma=0.95, tol=1e-11, method="jacobi")
    gs, sweeps = planning.value_iteration(arrays, gamma=0.95, tol=1e-6)
    assert np.abs(gs - ref).max() <= 1e-6
    assert sweeps < 50 < 400 < jacobi_sweeps


def test_warm_start_from_solution_is_immediate():
    rng = np.random.default_rng(7)
    mdp = random_mdp(rng)
    cold = solve(mdp, gamma=0.95)
    warm = solve(mdp, gamma=0.95, value0=cold.value)
    assert warm.sweeps <= 3 < cold.sweeps
    assert np.abs(warm.value - cold.value).max() <= 1e-6


def test_pinned_states_keep_their_value_and_forbidden_actions_are_ignored():
    rng = np.random.default_rng(3)
    mdp = random_mdp(rng, n_states=50, p_done=0.0)
    arrays = planning.PlanningArrays.from_mdp(mdp)
    pinned = np.array([3, 17])
    arrays.order = arrays.order[~np.isin(arrays.order, pinned)]
    arrays.rsa[:, 1] = -np.inf  # action 1 forbidden everywhere
    v0 = np.zeros(50)
    v0[pinned] = [100.0, -100.0]
    v, _ = planning.value_iteration(arrays, gamma=0.9, tol=1e-8, value0=v0)
    assert np.array_equal(v[pinned], [100.0, -100.0])
    q = planning.q_values(arrays, v, 0.9)
    assert np.all(q[:, 1] == -np.inf)
    free = np.setdiff1d(np.arange(50), pinned)
    assert np.allclose(q[free].max(axis=1), v[free], atol=1e-7)


def test_prioritized_sweeping_tracks_a_model_change():
    rng = np.random.default_rng(11)
    mdp = random_mdp(rng, n_states=400, p_done=0.05)
    arrays = planning.PlanningArrays.from_mdp(mdp)
    gamma, threshold = 0.95, 1e-5
    value, _ = planning.value_iteration(arrays, gamma=gamma, tol=1e-9)
    # predecessor lists in the layout seapot.model keeps
    s_count, a_count, k_count = arrays.succ.shape
    head = np.full(s_count, -1, np.int64)
    nxt_e, pair_e, slot_e = [], [], []
    for s in range(s_count):
        for a in range(a_count):
            for k in range(k_count):
                t = arrays.succ[s, a, k]
                nxt_e.append(head[t])
                pair_e.append(s * a_count + a)
                slot_e.append(k)
                head[t] = len(nxt_e) - 1
    preds = (head, np.array(nxt_e), np.array(pair_e), np.array(slot_e, np.int32))
    sweeper = planning.PrioritizedSweeper(s_count, value, threshold)
    pinned = np.zeros(s_count, np.bool_)
    for s in rng.choice(s_count, size=10, replace=False):
        arrays.rsa[s] += 5.0  # a large change in one state's rewards
        sweeper.push(int(s))
        done = sweeper.run(arrays, value, pinned, preds, gamma)
        assert done > 0
    exact, _ = planning.value_iteration(arrays, gamma=gamma, tol=1e-9, value0=value)
    assert np.abs(value - exact).max() <= gamma * threshold / (1 - gamma) + 1e-9
    assert np.abs(exact - planning.value_iteration(
        planning.PlanningArrays.from_mdp(mdp), gamma=gamma, tol=1e-9)[0]).max() > 1.0


def test_evaluate_policy_counts_steps_to_the_goal():
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=False)
    mdp = TabularMDP.from_gymnasium_env(env)
    sol = solve(mdp, gamma=0.95)
    start = env.unwrapped.initial_state_distrib
    assert evaluate_policy(mdp, sol.policy, start, horizon=6) == pytest.approx(1.0)
    assert evaluate_policy(mdp, sol.policy, start, horizon=5) == 0.0


def test_bad_parameters_are_config_errors():
    mdp = random_mdp(np.random.default_rng(0), n_states=5)
    with pytest.raises(ConfigError, match="gamma"):
        solve(mdp, gamma=1.0)
    with pytest.raises(ConfigError, match="value0"):
        solve(mdp, value0=np.zeros(4))
    with pytest.raises(ConfigError, match="method"):
        planning.value_iteration(planning.PlanningArrays.from_mdp(mdp), method="newton")


def test_states_without_actions_are_worth_no_action_value():
    # Regression: a state with every action forbidden formed a "closed" block of its own, and
    # MacQueen's extrapolation turned its single step from the lower bound into 380.
    from seapot import planning

    succ = np.zeros((3, 2, 1), np.int64)
    cont = np.zeros((3, 2, 1))
    rsa = np.full((3, 2), -np.inf)
    rsa[0, 0], succ[0, 0, 0], cont[0, 0, 0] = -1.0, 1, 1.0
    arrays = planning.PlanningArrays(succ, cont, rsa, np.arange(3, dtype=np.int32))
    value, _ = planning.value_iteration(arrays, 0.95)
    np.testing.assert_allclose(value, [-1.0 + 0.95 * planning.NO_ACTION_VALUE, 0.0, 0.0])


def test_sweeper_queue_pops_highest_priority_first_with_raised_keys():
    """The heap keeps each key beside its state: interleaved pushes, raised keys and pops
    always pop the largest pending key, each queued state once."""
    rng = np.random.default_rng(3)
    n = 300
    sw = planning.PrioritizedSweeper(n, np.zeros(n))
    pending: dict[int, float] = {}
    for _ in range(20):
        for _ in range(int(rng.integers(1, 200))):  # repeated pushes raise a key, never lower it
            s, p = int(rng.integers(n)), float(rng.random())
            sw.push(s, p)
            pending[s] = max(pending.get(s, 0.0), p)
        for _ in range(int(rng.integers(1, sw.size + 1))):
            s, sw.size = planning._heap_pop(sw.heap, sw.pos, sw.key, sw.size)
            assert pending.pop(s) >= max(pending.values(), default=0.0)
            assert sw.pos[s] == -1
    assert sorted(pending) == sorted(sw.heap[:sw.size].tolist())
    while sw.size:  # down to the last few, where a sift has one child to look at
        s, sw.size = planning._heap_pop(sw.heap, sw.pos, sw.key, sw.size)
        assert pending.pop(s) >= max(pending.values(), default=0.0)
    assert not pending


@pytest.mark.parametrize("seed", range(4))
def test_layout_sorts_by_component_then_order_and_pins_the_rest_last(seed):
    """The compiled layout puts active states in (component, rank in `order`) order, as a
    lexsort would, and its blocks are exactly the components."""
    rng = np.random.default_rng(seed)
    mdp = random_mdp(rng, self_loops=True, p_done=0.05)
    arrays = planning.PlanningArrays.from_mdp(mdp)
    arrays.order = arrays.order[rng.random(arrays.order.size) < 0.8]  # some states pinned
    layout = arrays.layout()
    active = np.zeros(arrays.n_states, bool)
    active[arrays.order] = True
    comp, _ = planning._scc(arrays.succ, arrays.cont, active)
    rank = np.empty(arrays.n_states, np.int64)
    rank[arrays.order] = np.arange(arrays.order.size)
    act = arrays.order[np.lexsort((rank[arrays.order], comp[arrays.order]))]
    assert layout.perm[:act.size].tolist() == act.tolist()
    assert layout.perm[act.size:].tolist() == np.flatnonzero(~active).tolist()
    blocks = [comp[layout.perm[lo:hi]] for lo, hi in zip(layout.block_ptr[:-1], layout.block_ptr[1:])]
    assert all(b.size and (b == b[0]).all() for b in blocks)
    assert len({int(b[0]) for b in blocks}) == len(blocks)


def _textbook_pops(ops):
    """A plain binary max-heap with raise-key, the sweeper's reference: (pop order, queued)."""
    heap, key = [], {}

    def up(i):
        while i > 0 and key[heap[(i - 1) // 2]] < key[heap[i]]:
            heap[i], heap[(i - 1) // 2] = heap[(i - 1) // 2], heap[i]
            i = (i - 1) // 2

    out = []
    for op, s, p in ops:
        if op == "push":
            if s in key:
                if p > key[s]:
                    key[s] = p
                    up(heap.index(s))
            else:
                key[s] = p
                heap.append(s)
                up(len(heap) - 1)
        else:
            top, last = heap[0], heap.pop()
            if heap:
                heap[0], i = last, 0
                while 2 * i + 1 < len(heap):
                    c = 2 * i + 1
                    if c + 1 < len(heap) and key[heap[c + 1]] > key[heap[c]]:
                        c += 1
                    if key[heap[c]] <= key[heap[i]]:
                        break
                    heap[i], heap[c] = heap[c], heap[i]
                    i = c
            del key[top]
            out.append(top)
    return out, set(key)


def test_sweeper_queue_breaks_ties_as_a_textbook_heap():
    """Equal priorities are common (predecessors reached with the same probability), and
    which of them is backed up first changes the values: the pop order, ties included, is
    that of a plain binary heap."""
    rng = np.random.default_rng(5)
    n = 60
    ops = []
    for _ in range(30):
        for _ in range(int(rng.integers(1, 30))):  # priorities 1, 2, 3: many ties
            ops.append(("push", int(rng.integers(n)), float(rng.integers(1, 4))))
        queued = _textbook_pops(ops)[1]
        ops += [("pop", -1, 0.0)] * int(rng.integers(0, len(queued) + 1))
    ops += [("pop", -1, 0.0)] * len(_textbook_pops(ops)[1])  # and drain it
    sw = planning.PrioritizedSweeper(n, np.zeros(n))
    got = []
    for op, s, p in ops:
        if op == "push":
            sw.push(s, p)
        else:
            s, sw.size = planning._heap_pop(sw.heap, sw.pos, sw.key, sw.size)
            got.append(s)
    assert got == _textbook_pops(ops)[0]


def test_layout_of_a_model_with_every_state_pinned_has_one_empty_block():
    rng = np.random.default_rng(0)
    arrays = planning.PlanningArrays.from_mdp(random_mdp(rng, self_loops=True, p_done=0.05))
    arrays.order = arrays.order[:0]
    layout = arrays.layout()
    assert layout.n_active == 0 and layout.block_ptr.tolist() == [0, 0]
    assert sorted(layout.perm.tolist()) == list(range(arrays.n_states))
