"""What the default does where a change takes something away: hopes that what the source ruled
out is open (`seapot.widening`, `TargetModel.hope`), the sensor seeing farther, new ground."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.change import ChangeMonitor
from seapot.driver import Driver
from seapot.events import EventBus, EventRecorder
from seapot.experience import Experience, TaskSlices
from seapot.source import SourceKnowledge
from seapot.target_model import TargetModel, Verdict, auto_m_new
from seapot.transfer import SeapotAgent, SeapotConfig
from voxelhome.house import House

ROOMS = [
    "#############",
    "#.....#.....#",
    "#.....D....1#",
    "#.....#.....#",
    "#.....#.....#",
    "#.....#.....#",
    "#.....#.....#",
    "#.....D.....#",
    "#############",
]


def _house(name: str, walled_rows: tuple[int, ...]) -> House:
    """Two rooms joined at (6, 2) and (6, 7), with the doorways of `walled_rows` walled up."""
    plan = [row[:6] + "#" + row[7:] if i in walled_rows else row for i, row in enumerate(ROOMS)]
    return House(name=name, plan=plan, landmarks={"1": "goal"})


NAV = {"kind": "navigate", "goal": "goal"}


def _case(house: House, shut=(), opened=()):
    kwargs = {"house": house, "task": NAV, "start": (2, 2, 1)}
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kwargs), np.random.default_rng(0))
    target = gym.make("voxelhome/House-v0", **kwargs)
    for x, y in opened:
        target.unwrapped.world.remove(x, y)
    for x, y in shut:
        target.unwrapped.world.place(x, y)
    return source, target


def _run(source, env, config, seed, episodes):
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    agent = SeapotAgent(source, config, rng=np.random.default_rng(seed), bus=bus, env=env)
    driver = Driver(env, agent, bus=bus, seed=seed)
    return [driver.run_episode() for _ in range(episodes)], rec, agent


def test_successor_if_open_is_the_cell_ahead():
    env = gym.make("voxelhome/House-v0", house=_house("walled", (7,)), task=NAV)
    u = env.unwrapped
    facing_wall = u.encode(u._cell_index(5, 3), 1, 0, 0)  # east, the wall (6, 3) ahead
    facing_out = u.encode(u._cell_index(1, 1), 0, 0, 0)  # north, the outer wall ahead
    ahead = u.successor_if_open(np.array([facing_wall]), 0)[0]
    assert tuple(u.state_cells(np.array([ahead]))[0]) == (6, 3) and u.decode(ahead)[1] == 1
    assert u.successor_if_open(np.array([facing_out]), 0)[0] == u.encode(u._cell_index(1, 0), 0, 0, 0)
    assert u.successor_if_open(np.array([facing_wall]), 1)[0] == -1  # a turn goes nowhere new
    edge = u.encode(u._cell_index(0, 0), 0, 0, 0)  # (0, 0) facing north: outside the house
    assert u.successor_if_open(np.array([edge]), 0)[0] == -1


def test_a_hope_raises_the_value_until_tried():
    source, env = _case(_house("walled", (7,)))
    u = env.unwrapped
    model = TargetModel(source, Experience(TaskSlices(source, 1), 3), actions=np.array([0, 1, 2]))
    x = u.encode(u._cell_index(5, 3), 1, 0, 0)  # facing the wall (6, 3), the goal room beyond it
    beyond = u.encode(u._cell_index(7, 3), 1, 0, 0)
    before = model.value[x]
    assert model.hope(np.array([x]), 0, np.array([beyond])) == [x]
    assert model.hoped[x, 0] and model.value[x] > before + 1.0
    model.observe(x, 0, -1.0, x, False)  # tried: it stayed put, the wall is there
    assert not model.hoped[x, 0] and model.value[x] == pytest.approx(before, abs=0.01)


def test_a_wall_opened_beyond_a_shut_doorway_is_found_in_the_first_episode():
    # The near doorway shut, a wall the source had opened five cells away: the patched model
    # says the goal cannot be reached. Without widening the agent pushes against what it knows
    # until the step limit; with it, it tries the walls nearest first and goes through.
    source, env = _case(_house("walled", (7,)), shut=[(6, 2)], opened=[(6, 7)])
    limit = env.unwrapped.max_steps
    for seed in range(3):
        results, rec, agent = _run(source, env, SeapotConfig(), seed, episodes=2)
        assert all(done for _, _, done in results), seed
        assert results[0][1] < 150, "the first episode finds the opening far from the step limit"
        assert any(e.signal == "short" for e in rec.of("change_detected"))
        assert agent.widening.tried
        source, env = _case(_house("walled", (7,)), shut=[(6, 2)], opened=[(6, 7)])
    results, _, _ = _run(source, env, SeapotConfig(widen=None), 0, episodes=1)
    assert results[0][1] == limit and not results[0][2]


def test_widening_is_not_drawn_where_a_detour_is_known():
    # The near doorway shut with the far one open: a detour, not a dead end; no hope is raised.
    source, env = _case(_house("plain", ()), shut=[(6, 2)])
    results, rec, agent = _run(source, env, SeapotConfig(), 0, episodes=3)
    assert all(done for _, _, done in results)
    assert not agent.widening.tried and not any(e.signal == "short" for e in rec.of("change_detected"))


def test_active_exploration_finds_a_shortcut_out_of_the_sensors_sight():
    # The rooms joined only at (6, 7); the target opens (6, 1), which no pose the source's
    # policy reaches sees. No change is ever detected; only active exploration finds it.
    house = _house("far", (2,))
    found = {}
    for eps in (0.0, 0.03):
        hits = 0
        for seed in range(3):
            source, env = _case(house, opened=[(6, 1)])
            _, rec, agent = _run(source, env, SeapotConfig(active_epsilon=eps), seed, episodes=30)
            cells = env.unwrapped.state_cells(np.array([e.next_state for e in rec.of("step")]))
            hits += bool(((cells[:, 0] == 6) & (cells[:, 1] == 1)).any())
        found[eps] = hits
    assert found[0.0] == 0 and found[0.03] == 3, found


def test_the_sensor_seeing_farther_hopes_rather_than_explores_every_wall():
    # A bench of the source taken away: where the sensor sees farther, hoping the closure's
    # ruled-out pairs open spends a fraction of the exploration of a sub-space valuing every
    # wall at the bound, for returns as good (docs/results/agent.md, table (d)).
    explored, returns = {}, {}
    for opened in ("hope", "explore"):
        explored[opened], returns[opened] = 0, []
        for seed in range(3):
            kwargs = {"house": "household", "task": {"kind": "navigate", "goal": "study"}}
            src_env = gym.make("voxelhome/House-v0", **kwargs)
            for x in (6, 7, 8):
                src_env.unwrapped.world.place(x, 8)
            source = SourceKnowledge.from_model(src_env, np.random.default_rng(0))
            env = gym.make("voxelhome/House-v0", **kwargs)
            results, _, agent = _run(source, env, SeapotConfig(opened=opened), seed, episodes=15)
            explored[opened] += agent.exploration_steps
            returns[opened] += [r for r, _, _ in results]
    assert explored["hope"] < explored["explore"] / 2, explored
    assert np.mean(returns["hope"]) >= np.mean(returns["explore"]) - 1.0, returns


def test_transitions_from_new_ground_are_learning_not_changes():
    kwargs = {"house": "household", "task": {"kind": "navigate", "goal": "study"}}
    src_env = gym.make("voxelhome/House-v0", **kwargs)
    src_env.unwrapped.world.place(6, 8)
    source = SourceKnowledge.from_model(src_env, np.random.default_rng(0))
    u = src_env.unwrapped
    slices = TaskSlices(source, 1)
    model = TargetModel(source, Experience(slices, 3))
    on_bench = u.encode(u._cell_index(6, 8), 1, 0, 0)  # new ground once the bench is gone
    nxt = u.encode(u._cell_index(7, 8), 1, 0, 0)
    assert not model.visited[on_bench]
    verdict = model.observe(on_bench, 0, -1.0, nxt, False)
    assert verdict == Verdict.NEW_GROUND
    monitor = ChangeMonitor(source, slices, ("model",), None)
    assert monitor.check(on_bench, 0, nxt, False, np.zeros(0), verdict) is None


def test_m_new_is_read_off_the_sources_noise():
    household = SourceKnowledge.from_model(gym.make("voxelhome/HouseholdNav-v0"), np.random.default_rng(0))
    assert auto_m_new(household) == 2  # 80/20: both samples slips in 4% of pairs
    lake = SourceKnowledge.from_model(gym.make("FrozenLake-v1", is_slippery=True), np.random.default_rng(0))
    assert auto_m_new(lake) == 8  # thirds: (2/3)^8 = 0.04
    assert auto_m_new(SourceKnowledge.from_model(gym.make("FrozenLake-v1", is_slippery=False),
                                                 np.random.default_rng(0))) == 1


def test_rings_searching_a_shortfall_are_not_cut_short_by_an_active_one():
    source, env = _case(_house("walled", (7,)), shut=[(6, 2)], opened=[(6, 7)])
    agent = SeapotAgent(source, SeapotConfig(), rng=np.random.default_rng(0), env=env)
    u, w = env.unwrapped, agent.widening
    centre = u.encode(u._cell_index(5, 2), 1, 0, 0)
    assert w.start(centre) and w.pending
    pending = set(w.pending)
    assert not w.start(u.encode(u._cell_index(2, 5), 0, 0, 0), forced=True)  # the sensor sees farther
    assert w.centre == centre and w.pending == pending and not w.forced


def test_no_run_stays_trapped_behind_walls_opened_two_deep():
    # Claim 5's renovated T2: the way out of the pocket at the top right runs through (3, 3)
    # and (3, 4), both wall in the source. A hope that stopped at one wall block's thickness
    # left these runs trapped (last 10 episodes -68 to -171).
    from seapot.experiments.claims import TASKS

    t2 = TASKS[2]
    kwargs = {"house": "taxi", "task": {"kind": "navigate", "goal": "blue"}}
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kwargs), np.random.default_rng(0))
    for seed in (1, 11, 17):
        env = gym.make("voxelhome/House-v0", **kwargs)
        for x, y in t2.cleared:
            env.unwrapped.world.remove(x, y)
        for x, y in t2.cells:
            env.unwrapped.world.place(x, y, t2.block)
        agent = SeapotAgent(source, SeapotConfig(), rng=np.random.default_rng(seed), env=env)
        driver = Driver(env, agent, seed=seed)
        returns = [driver.run_episode()[0] for _ in range(60)]
        assert np.mean(returns[-10:]) > 0, (seed, returns[-10:])  # the optimum is 9.6


def test_the_final_policy_is_the_model_without_its_hopes():
    # A wall hoped open and not yet tried draws the agent to try it, but the policy it ends
    # with (scored exactly in docs/results/agent.md) takes it as the wall it may still be.
    source, env = _case(_house("walled", (7,)))
    u = env.unwrapped
    model = TargetModel(source, Experience(TaskSlices(source, 1), 3), actions=np.array([0, 1, 2]))
    x = u.encode(u._cell_index(5, 3), 1, 0, 0)
    before = model.greedy_policy(source.source_policy)
    model.hope(np.array([x]), 0, np.array([u.encode(u._cell_index(7, 3), 1, 0, 0)]))
    assert model.greedy(x, int(source.source_policy[x])) == 0  # it goes for the hope
    assert np.array_equal(model.greedy_policy(source.source_policy), before)
