"""The target model: the source model patched by observation, its value kept current."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import voxelhome  # noqa: F401
from seapot import planning
from seapot.driver import Driver
from seapot.experience import Experience, TaskSlices
from seapot.source import SourceKnowledge
from seapot.target_model import TargetModel, Verdict
from seapot.transfer import SeapotAgent, SeapotConfig

N, E, S, W = 0, 1, 2, 3
FORWARD, LEFT, RIGHT = 0, 1, 2


def _model(env, slices=1, **kwargs):
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    return source, TargetModel(source, Experience(TaskSlices(source, slices)), **kwargs)


def _state(u, x, y, h, p=0, d=0):
    return u.encode(u._cell_index(x, y), h, p, d)


def test_it_starts_as_the_source_model_and_value():
    env = gym.make("voxelhome/HouseholdNav-v0")
    source, model = _model(env)
    visited = model.visited
    assert np.allclose(model.value[visited], source.value[visited], atol=1e-4)
    pi = model.greedy_policy(source.source_policy)
    assert (pi[visited] == source.source_policy[visited]).all()


def test_a_new_successor_replaces_the_pair_and_the_value_follows():
    env = gym.make("voxelhome/HouseholdNav-v0")
    u = env.unwrapped
    source, model = _model(env)
    door = _state(u, 4, 6, E)  # in the doorway between the living room and the study, facing east
    before = model.value.copy()
    assert model.observe(door, FORWARD, -1.0, door, False) == Verdict.NEW_SUCCESSOR  # a block
    assert model.patched[door, FORWARD] and not model.patched[door, LEFT]
    assert model.likeliest(door, FORWARD) == door
    # The value where the source walked through the doorway has dropped, upstream too, but
    # exact planning in the patched model agrees with what sweeping kept.
    west = _state(u, 2, 6, E)
    assert model.value[door] < before[door] - 0.5 and model.value[west] < before[west]
    exact, _ = planning.value_iteration(model.arrays, gamma=model.gamma, value0=model.value)
    assert np.abs(exact - model.value).max() < 0.5
    assert model.greedy(door, FORWARD) != FORWARD
    # A slip is an outcome the source saw: no patch.
    assert model.observe(_state(u, 3, 6, E), FORWARD, -1.0, _state(u, 3, 6, N), False) == Verdict.EXPECTED


def test_a_hole_patches_every_way_in():
    desc_source, desc_target = ["SFF", "FFF", "FFG"], ["SFF", "FHF", "FFG"]
    env = gym.make("FrozenLake-v1", desc=desc_source, is_slippery=True)
    source, model = _model(env)
    hole = 4
    into = [(s, a) for s in range(9) for a in range(4) if (model.src_succ[s, a][model.src_prob[s, a] > 0] == hole).any()]
    assert len(into) > 4
    s, a = into[0]
    assert model.observe(s, a, 0.0, hole, True) == Verdict.NEW_ARRIVAL
    # Every pair that may lead into the hole now ends there, not only the one seen.
    for s, a in into:
        k = np.flatnonzero(model.src_succ[s, a] == hole)[0]
        assert model.arrays.cont[s, a, k] == 0.0
        assert not model.patched[s, a]  # the rest of each row is still the source's
    assert model.verdict(*into[-1], 0.0, hole, True)[0] == Verdict.EXPECTED
    truth = gym.make("FrozenLake-v1", desc=desc_target, is_slippery=True)
    from seapot.mdp import TabularMDP, solve
    optimum = solve(TabularMDP.from_gymnasium_env(truth), gamma=model.gamma)
    live = np.arange(9) != hole  # (the hole's own value is never used: arriving ends)
    assert np.abs(model.value - optimum.value)[live].max() < 0.005


def test_a_hole_that_is_gone_becomes_new_ground():
    env = gym.make("FrozenLake-v1", desc=["SFF", "FHF", "FFG"], is_slippery=False)
    source, model = _model(env, m_new=3)
    hole = 4
    assert model.visited[hole]  # the source "acted" there: its rows are an absorbing end
    assert model.observe(1, 1, 0.0, hole, False) == Verdict.NEW_ARRIVAL  # down from (0, 1)
    assert not model.visited[hole]
    assert model.value[hole] == model.new_ground_value  # optimistic until tried
    for _ in range(2):
        model.observe(hole, 2, 0.0, 5, False)  # right
        assert model.q(hole)[2] == model.new_ground_value  # not known after 1 or 2 visits
    model.observe(hole, 2, 0.0, 5, False)
    assert model.known(hole, 2) and model.q(hole)[2] < model.new_ground_value


def test_a_move_seen_in_one_task_slice_patches_the_pose_in_every_slice():
    env = gym.make("voxelhome/Household-v0")
    u = env.unwrapped
    source, model = _model(env, slices=u.task_slices)
    K = u.task_slices
    s = _state(u, 4, 6, E, p=1, d=2)
    model.observe(s, FORWARD, -1.0, s, False)
    pose = s // K
    assert model.patched[pose * K:(pose + 1) * K, FORWARD].all()
    assert model.patched.sum() == K


def _cup_to_the_study(seed: int):
    """The household's cup from the kitchen to the study, from (2, 7) facing north: env, driver."""
    kw = dict(house="household", task={"kind": "pick_and_place", "source": "kitchen", "destination": "study"},
              start=(2, 7, 0))
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kw), np.random.default_rng(0))
    env = gym.make("voxelhome/House-v0", **kw)
    agent = SeapotAgent(source, SeapotConfig(), rng=np.random.default_rng(seed), env=env)
    return env, Driver(env, agent, seed=seed)


def test_ties_are_tight_enough_to_leave_a_blocked_doorway():
    # With gamma = 0.95 the long way round from a blocked doorway is worth about as much as
    # bumping into it forever (0.04 apart). When a tie was 0.76 wide the source's forward won
    # it, and the agent pushed against the block until the step limit.
    first = []
    for seed in range(5):
        env, driver = _cup_to_the_study(seed)
        env.unwrapped.world.place(2, 4)
        first.append(driver.run_episode())
    assert all(done for _, _, done in first), first
    assert np.mean([r for r, _, _ in first]) > -100, first  # the optimum is -58.4


def test_what_was_seen_of_a_pair_before_it_changed_is_forgotten():
    env = gym.make("voxelhome/HouseholdNav-v0")
    u = env.unwrapped
    source, model = _model(env)
    door, through = _state(u, 4, 6, E), _state(u, 5, 6, E)
    model.observe(door, FORWARD, -1.0, through, False)  # walked through before the block
    model.observe(door, FORWARD, -1.0, door, False)  # then blocked
    assert model.prob[door, FORWARD].max() == 1.0 and model.likeliest(door, FORWARD) == door
    assert model.experience.visits(door, FORWARD) == 1
    model.observe(door, FORWARD, -1.0, _state(u, 4, 6, N), False)  # a slip, after the change: kept
    assert model.experience.visits(door, FORWARD) == 2


def test_a_doorway_walked_through_and_then_blocked_costs_one_detour():
    # Found in the viewer: a block dropped on a doorway the agent had used. Its patched row
    # still held the earlier walk through, so the agent pushed against the block about 50
    # times (a 1-in-k chance of passing looked better than the long way round): -138 to -188
    # in the next episode. The optimum is -58.4.
    after = []
    for seed in range(4):
        env, driver = _cup_to_the_study(seed)
        driver.run_episode()
        env.unwrapped.world.place(2, 4)
        after.append(driver.run_episode()[0])
    assert max(after) > -100 and np.mean(after) > -100, after


def test_a_block_patched_in_is_given_back_when_the_view_opens():
    env = gym.make("voxelhome/HouseholdNav-v0")
    u = env.unwrapped
    source, model = _model(env)
    door, through = _state(u, 4, 6, E), _state(u, 5, 6, E)
    before = model.value[door]
    model.observe(door, FORWARD, -1.0, door, False)  # blocked
    assert model.patched[door, FORWARD] and model.value[door] < before - 0.5
    assert model.unpatch_blocked(np.array([door, through]), np.array([FORWARD, LEFT, RIGHT])) == 1
    assert not model.patched[door, FORWARD] and model.likeliest(door, FORWARD) == through
    assert model.experience.visits(door, FORWARD) == 0
    assert abs(model.value[door] - before) < 0.05


def test_an_obstacle_added_then_removed_is_walked_through_again_once_seen():
    # The viewer's click to remove a block: the distance sensor reads farther than it did
    # lately, and the pairs patched as blocked there get the source's rows back. (Where the
    # agent's detour never faces the doorway again, nothing tells it; seed 0 faces it.)
    kw = dict(house="household", task={"kind": "navigate", "goal": "study"}, start=(2, 7, E))
    env = gym.make("voxelhome/House-v0", **kw)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    agent = SeapotAgent(source, SeapotConfig(), rng=np.random.default_rng(0), env=env)
    driver = Driver(env, agent, seed=0)
    driver.run_episode()
    env.unwrapped.world.place(4, 6)
    blocked = [driver.run_episode()[0] for _ in range(4)]
    env.unwrapped.world.remove(4, 6)
    reopened = [driver.run_episode()[0] for _ in range(8)]
    assert np.mean(reopened[-4:]) > np.mean(blocked[-3:]) + 8, (blocked, reopened)


def _episodes_of_the_moved_table(episodes: int = 2):
    """Every array of the target model (and its counts) after episodes of scenario 05."""
    from pathlib import Path

    from seapot.run.session import start_run
    from seapot.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios/05_pick_and_place_moved_table.toml"
    session = start_run(load_scenario(path), "seapot", None, run=0)
    for _ in range(episodes):
        session.run_episode()
    m = session.agent.model
    seen = m.experience.seen
    return [m.arrays.succ, m.arrays.cont, m.arrays.rsa, m.prob, m.value, m.patched, m._patched_slots,
            m.edges.head, m.edges.nxt[:m.edges.n], m.edges.pair[:m.edges.n], m.edges.slot[:m.edges.n],
            m.sweeper.propagated, np.array([m.edges.n, m.sweeper.size, m.sweeper.backups]), m.arrived,
            m.visited, seen.succ, seen.done, seen.count, seen.reward_sum, seen.total, seen.n_slots]


def _same(ours, theirs):
    assert len(ours) == len(theirs)
    for x, y in zip(ours, theirs):
        assert x.shape == y.shape and np.array_equal(x, y)


def test_patching_every_slice_at_once_is_patching_them_one_by_one(monkeypatch):
    from seapot.target_model import TargetModel

    monkeypatch.setattr(TargetModel, "observe", TargetModel._observe)  # the step-by-step path
    calls = []
    real = TargetModel._patch_all
    monkeypatch.setattr(TargetModel, "_patch_all", lambda self, states, a: (calls.append(len(states)),
                                                                           real(self, states, a)))
    batched = _episodes_of_the_moved_table()
    assert calls and max(calls) > 1  # an observation patched several slices at once
    monkeypatch.setattr(TargetModel, "_patch_all", lambda self, states, a: [self._patch(int(x), a) for x in states])
    _same(batched, _episodes_of_the_moved_table())


def test_one_compiled_observe_is_the_step_by_step_observe(monkeypatch):
    from seapot import target_model
    from seapot.target_model import TargetModel

    kernel, verdicts = target_model._observe_common, []

    def counted(*args):
        out = kernel(*args)
        verdicts.append(int(out[0]))
        return out

    monkeypatch.setattr(target_model, "_observe_common", counted)
    compiled = _episodes_of_the_moved_table(12)
    taken = [v for v in verdicts if v >= 0]
    # most transitions take the one call, patching ones (new successors, new ground) among them
    assert len(taken) > 0.9 * len(verdicts) and {1, 3} & set(taken) and -1 in verdicts
    monkeypatch.setattr(TargetModel, "observe", TargetModel._observe)
    _same(compiled, _episodes_of_the_moved_table(12))


def test_settle_solves_the_swept_values_to_within_the_tie_in_place():
    env = gym.make("voxelhome/House-v0", house="household", task={"kind": "navigate", "goal": "study"})
    _, model = _model(env.unwrapped)
    u = env.unwrapped
    s = _state(u, 4, 7, N)
    for _ in range(3):  # the doorway seen shut: patched, swept
        model.observe(s, FORWARD, -1.0, s, False)
    exact, _ = planning.value_iteration(model.arrays, gamma=model.gamma, tol=1e-10, value0=model.value.copy())
    # what sweeping leaves: values within gamma * threshold / (1 - gamma) of the fixed point
    bound = model.gamma * model.sweeper.threshold / (1 - model.gamma)
    model.value[:] += np.random.default_rng(0).uniform(-bound, bound, model.value.size)
    array = model.value
    model.settle()
    assert model.value is array  # the target-value potential reads this very array
    assert np.abs(model.value - exact).max() <= model.tie < bound
    assert np.array_equal(model.sweeper.propagated, model.value)


def test_a_state_met_again_and_again_has_the_model_settled_at_k_2k_4k_visits(monkeypatch):
    env = gym.make("voxelhome/House-v0", house="household", task={"kind": "navigate", "goal": "study"})
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    settled = []
    agent = SeapotAgent(source, SeapotConfig(resolve_loops=3), rng=np.random.default_rng(0), env=env)
    monkeypatch.setattr(agent.model, "settle", lambda: settled.append(agent.t))
    obs, info = env.reset(seed=0)
    agent.begin_episode(0, np.zeros(1), 0)
    for _ in range(25):
        agent.act(7)
    assert len(settled) == 4  # at 3, 6, 12 and 24 visits
    agent.begin_episode(0, np.zeros(1), 1)  # a new episode counts afresh
    for _ in range(2):
        agent.act(7)
    assert len(settled) == 4
    off = SeapotAgent(source, SeapotConfig(resolve_loops=0), rng=np.random.default_rng(0), env=env)
    monkeypatch.setattr(off.model, "settle", lambda: settled.append(-1))
    off.begin_episode(0, np.zeros(1), 0)
    for _ in range(25):
        off.act(7)
    assert len(settled) == 4
