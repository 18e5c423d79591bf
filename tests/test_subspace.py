"""Sub-space extraction on hand-made worlds, worked out by hand (Definitions 3.3-3.4, Lemma 3.7)."""

from __future__ import annotations

import numpy as np
import pytest

from seapot.exceptions import ConfigError
from seapot.potentials import ManhattanPotential, SourceValuePotential, make_potential
from seapot.subspace import Reachability, closure, extract_subspace, frontier
from voxelhome import House, VoxelHomeEnv

N, E, S, W = range(4)
NAV = np.array([0, 1, 2])

# A wall with a doorway D at (3, 1); the task's goal landmark g at (6, 1).
DOOR_PLAN = House(name="door", plan=["...#...", "...D..g", "...#..."], landmarks={"g": "goal"})


def _env(house, slip):
    return VoxelHomeEnv(house=house, task={"kind": "navigate", "goal": "goal"}, slip=slip, sensor_noise=0.0)


def _reach(env):
    t = env.transition_table()
    return Reachability.from_model(t.next_state, t.prob)


def _states(env, cells):
    return sorted(env.encode(env._cell_index(x, y), h, 0, 0) for x, y, h in cells)


@pytest.mark.parametrize("slip", [0.0, 0.2])  # slip only adds turns, which A' has anyway
def test_closure_and_frontier_through_a_doorway(slip):
    env = _env(DOOR_PLAN, slip)
    reach = _reach(env)
    s0 = _states(env, [(2, 1, E)])[0]
    c = closure(reach, s0, 2, NAV)
    want_c = [(2, 1, E), (3, 1, E), (2, 1, N), (2, 1, S), (4, 1, E), (3, 1, N), (3, 1, S), (2, 0, N), (2, 1, W), (2, 2, S)]
    assert c.tolist() == _states(env, want_c)
    f = frontier(reach, c, NAV)
    # (3,1,N) and (3,1,S) face the wall beside the door, (2,0,N) and (2,2,S) the house's edge:
    # forward keeps them where they are, inside the closure, so they add only their turns.
    want_f = [(5, 1, E), (4, 1, N), (4, 1, S), (3, 1, W), (2, 0, W), (2, 0, E), (1, 1, W), (2, 2, E), (2, 2, W)]
    assert f.tolist() == _states(env, want_f)


def test_closure_in_an_open_room_corner():
    env = _env(House(name="room", plan=["...", "...", "..g"], landmarks={"g": "goal"}), 0.0)
    reach = _reach(env)
    s0 = _states(env, [(0, 0, N)])[0]  # in the corner, facing the edge
    c = closure(reach, s0, 1, NAV)
    assert c.tolist() == _states(env, [(0, 0, N), (0, 0, W), (0, 0, E)])
    f = frontier(reach, c, NAV)
    assert f.tolist() == _states(env, [(0, 0, S), (1, 0, E)])  # W faces the edge too


def test_zero_step_closure_is_the_state():
    env = _env(DOOR_PLAN, 0.2)
    reach = _reach(env)
    s0 = _states(env, [(2, 1, E)])[0]
    assert closure(reach, s0, 0, NAV).tolist() == [s0]
    with pytest.raises(ConfigError):
        closure(reach, s0, -1, NAV)


def test_local_goals_ordered_by_manhattan_potential():
    env = _env(DOOR_PLAN, 0.0)
    reach = _reach(env)
    s0 = _states(env, [(2, 1, E)])[0]
    sub = extract_subspace(reach, s0, 2, NAV, ManhattanPotential(env), subspace_id=7)
    cells = env.state_cells(sub.local_goals).tolist()
    assert cells[0] == [5, 1]  # one step from the goal (6, 1)
    assert sorted(map(tuple, cells[1:3])) == [(4, 1), (4, 1)]
    assert cells[3] == [3, 1]
    assert sub.potentials.tolist() == [-1, -2, -2, -3, -5, -5, -5, -5, -5]
    assert set(sub.local_goals.tolist()) == set(sub.frontier.tolist())
    assert not set(sub.local_goals.tolist()) & set(sub.closure.tolist())  # Theorem 3.8 (i)


def test_lookup_table_and_growth():
    env = _env(DOOR_PLAN, 0.0)
    reach = _reach(env)
    s0 = _states(env, [(2, 1, E)])[0]
    value = np.arange(env.n_states, dtype=float)
    sub = extract_subspace(reach, s0, 1, NAV, SourceValuePotential(value))
    for i, s in enumerate(sub.parent):
        assert sub.to_local(s) == i and sub.to_parent(i) == s
    assert sub.potentials.tolist() == sorted(value[sub.frontier].tolist(), reverse=True)
    new = env.n_states - 1
    assert sub.to_local(new) is None
    i = sub.add_state(new)
    assert sub.to_local(new) == i and new in sub
    g = sub.add_state(5, potential=1e9)
    assert sub.local_goals[0] == 5 and sub.is_goal(5) and 5 not in sub and sub.to_local(5) == g


def test_make_potential_errors():
    with pytest.raises(ConfigError, match="unknown potential 'x'"):
        make_potential("x", value=np.zeros(3))
    with pytest.raises(ConfigError, match="needs a value function"):
        make_potential("source_value")
    import gymnasium as gym

    with pytest.raises(ConfigError, match="state_cells"):
        ManhattanPotential(gym.make("FrozenLake-v1"))


def _reference_closure(reach, state, n, actions):
    """Definition 3.3 read literally: sets, one level at a time."""
    level, members = {state}, {state}
    for _ in range(n):
        level = {int(t) for s in level for a in actions for t in reach.succ[s, a][reach.known[s, a]]} - members
        members |= level
    return sorted(members)


def test_compiled_closure_and_frontier_match_the_definitions():
    env = VoxelHomeEnv(house="household", task={"kind": "navigate", "goal": "study"}, slip=0.2)
    reach = _reach(env)
    rng = np.random.default_rng(0)
    for _ in range(100):
        s, n = int(rng.integers(env.n_states)), int(rng.integers(0, 7))
        c = closure(reach, s, n, NAV)
        assert c.tolist() == _reference_closure(reach, s, n, NAV)
        beyond = {int(t) for x in c for a in NAV for t in reach.succ[x, a][reach.known[x, a]]} - set(c.tolist())
        assert frontier(reach, c, NAV).tolist() == sorted(beyond)


def test_the_compiled_heapsort_sorts_as_numpy_does():
    from seapot.subspace import _sorted

    rng = np.random.default_rng(1)
    for n in (0, 1, 2, 3, 5, 10, 100, 1000):
        for _ in range(5):
            x = rng.permutation(5000)[:n].astype(np.int64)
            padded = np.concatenate([x, rng.integers(0, 9, 7)])  # only x[:count] is sorted
            assert np.array_equal(_sorted(padded, n), np.sort(x))
