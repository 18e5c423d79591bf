"""MiniGrid through seapot.envs.minigrid: the contract's pieces, and transfer on our own cases
(a shut doorway, lava on the path, a wall opened) and MiniGrid's DistShift1 -> DistShift2."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("minigrid")

from seapot.driver import Driver  # noqa: E402
from seapot.envs.contract import contract  # noqa: E402
from seapot.envs.minigrid import FORWARD, LEFT, RIGHT, MiniGridAdapter, make  # noqa: E402
from seapot.envs.minigrid_cases import CASES, DOORWAY, build_case, optimum  # noqa: E402
from seapot.envs.simulate import model_by_stepping  # noqa: E402
from seapot.exceptions import ConfigError  # noqa: E402
from seapot.registry import make_agent  # noqa: E402
from seapot.source import SourceKnowledge  # noqa: E402

from scripted import Scripted  # noqa: E402


def test_four_rooms_keeps_one_layout_whatever_the_reset_seed():
    env = make("MiniGrid-FourRooms-v0")
    first = env.layout.kinds.copy()
    for seed in (1, 2, 3):
        _, info = env.reset(seed=seed)
        assert np.array_equal(env.layout.kinds, first) and info["state"] == env.layout.state(3, 15, 2)
    bare = gym.make("MiniGrid-FourRooms-v0").unwrapped
    bare.reset(seed=1)
    assert tuple(bare.agent_pos) != (3, 15) or bare.agent_dir != 2  # MiniGrid alone draws anew


def test_the_contract_of_a_minigrid_env():
    env = make("MiniGrid-DistShift1-v0", sensor="view")
    c = contract(gym.wrappers.RecordEpisodeStatistics(env))  # through one more wrapper
    assert c.n_states == 9 * 7 * 4 and c.navigation_actions.tolist() == [LEFT, RIGHT, FORWARD]
    assert c.sensor.key == "sensor" and c.sensor.readings(np.arange(3)).shape == (3, 49)
    obs, info = env.reset(seed=0)
    assert np.array_equal(c.adapter().features(obs, info), c.sensor.readings([info["state"]])[0])
    standable = c.standable()
    assert not standable[env.layout.state(0, 0, 0)]  # a wall
    assert not standable[env.layout.state(3, 1, 0)]  # lava
    assert not standable[env.layout.state(7, 1, 0)] and c.goal_mask()[env.layout.state(7, 1, 0)]
    assert standable[env.layout.state(1, 1, 0)]


def test_the_grid_model_is_the_simulators_model():
    # Two ways to the source model: read off the grid, or step MiniGrid from every pose.
    for name in ("passage_swap", "distshift"):
        for env in build_case(name):
            c = contract(env)
            a, b = c.model(), model_by_stepping(c)
            for key in ("next_state", "prob", "reward", "done"):
                assert np.array_equal(getattr(a, key), getattr(b, key)), (name, key)


def test_lava_ends_the_episode_as_a_failure():
    env = make("MiniGrid-DistShift1-v0")  # start (1, 1) facing east; lava at (3, 1)
    reward, steps, success = Driver(env, Scripted([FORWARD, FORWARD])).run_episode()
    assert (reward, steps, success) == (-1 - 100, 2, False)
    # The goal (7, 1): down to row 3, across, and up.
    route = [RIGHT, FORWARD, FORWARD, LEFT] + [FORWARD] * 6 + [LEFT, FORWARD, FORWARD]
    reward, steps, success = Driver(env, Scripted(route)).run_episode()
    assert (reward, steps, success) == (20 - 12, 13, True)


def test_a_bare_minigrid_env_says_to_wrap_it():
    bare = gym.make("MiniGrid-Empty-8x8-v0")
    with pytest.raises(ConfigError, match="MiniGridAdapter") as err:
        make_agent("seapot", bare, seed=0)
    assert "\n" not in str(err.value)


def test_edits_are_checked_and_kept_across_resets():
    env = make("MiniGrid-FourRooms-v0")
    env.edit("wall", [DOORWAY])
    env.reset(seed=4)
    assert not env.standable_states()[env.layout.state(*DOORWAY, 0)]
    with pytest.raises(ConfigError, match="outside"):
        env.edit("lava", [(40, 2)])
    with pytest.raises(ConfigError, match="kinds"):
        env.edit("sofa", [(2, 2)])
    with pytest.raises(ConfigError, match="agent stands"):
        env.edit("wall", [(3, 15)])
    with pytest.raises(ConfigError, match="sensors"):
        MiniGridAdapter(gym.make("MiniGrid-Empty-8x8-v0"), sensor="sonar")
    with pytest.raises(ConfigError, match="MiniGrid envs"):
        MiniGridAdapter(gym.make("FrozenLake-v1"))


def _run(case: str, method: str, episodes: int, seed: int = 0, **kwargs):
    source_env, target = build_case(case, **kwargs)
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    agent = make_agent(method, target, source=source, seed=seed)
    driver = Driver(target, agent, seed=seed)
    return [driver.run_episode() for _ in range(episodes)], agent, target


def test_a_shut_doorway_is_passed_in_the_first_episode():
    assert optimum(build_case("shut_doorway")[1]) == -10.0  # 30 steps round three rooms
    results, agent, _ = _run("shut_doorway", "seapot", 4)
    assert all(success for _, _, success in results)
    assert [r for r, _, _ in results[1:]] == [-10.0] * 3  # the optimum from episode 2
    assert agent.changes_detected > 0
    source_only, _, _ = _run("shut_doorway", "source", 2)
    assert not any(success for _, _, success in source_only)  # the source route is shut


def test_lava_on_the_path_is_met_once_then_avoided():
    results, agent, _ = _run("lava_on_path", "seapot", 5)
    assert results[0][2] is False and results[0][0] <= -100  # ends in the lava once
    assert all(success for _, _, success in results[1:]) and results[-1][0] == -10.0
    assert agent.changes_detected > 0
    source_only, _, _ = _run("lava_on_path", "source", 3)
    assert all(r <= -100 and not success for r, _, success in source_only)


def test_a_wall_opened_keeps_the_source_route():
    source_env, target = build_case("wall_opened")
    assert (optimum(source_env), optimum(target)) == (-10.0, 6.0)
    results, _, _ = _run("wall_opened", "seapot", 3)
    assert all(success for _, _, success in results)  # the old way round still works ...
    assert results[-1][0] >= -10.0  # ... at least as well as the source did


def test_distshift1_to_distshift2():
    source_env, target = build_case("distshift")
    assert source_env.base.strip2_row == 2 and target.base.strip2_row == 5
    assert (optimum(source_env), optimum(target)) == (8.0, 10.0)
    for method in ("seapot", "no_subspace", "model_transfer", "source"):
        results, _, _ = _run("distshift", method, 5, sensor="distance")
        assert all(success for _, _, success in results), method
        assert all(r >= 8.0 for r, _, _ in results), method
    # The rays see the lava strip that moved away; exploring beside the lava costs SEAPoT
    # a couple of episodes (docs/results/minigrid.md), then it is back on the source route.
    results, _, _ = _run("distshift", "seapot", 10)
    assert all(success and r >= 8.0 for r, _, success in results[-5:])


def test_every_case_builds_a_differing_pair():
    for name in CASES:
        source_env, target = build_case(name)
        assert not np.array_equal(source_env.layout.kinds, target.layout.kinds), name
    with pytest.raises(ConfigError, match="cases"):
        build_case("moat")


def test_learn_source_takes_a_minigrid_id(tmp_path):
    # Source knowledge by R-MAX (no model needed), then SEAPoT from it in an edited layout.
    from seapot.cli import main

    out = tmp_path / "empty.npz"
    assert main(["learn-source", "--env", "MiniGrid-Empty-6x6-v0", "--episodes", "30", "--seed", "0",
                 "--out", str(out), "--env-kwargs", '{"start": "random"}', "--no-progress"]) == 0
    source = SourceKnowledge.load(out)
    target = make("MiniGrid-Empty-6x6-v0", edits=[("wall", [(2, 1)])])  # ahead of the start (1, 1)
    assert source.n_states == target.n_states == 6 * 6 * 4
    driver = Driver(target, make_agent("seapot", target, source=source, seed=0), seed=0)
    assert all(success for _, _, success in (driver.run_episode() for _ in range(3)))
    assert main(["learn-source", "--env", "MiniGrid-Empty-6x6-v0", "--episodes", "1",
                 "--out", str(out), "--env-kwargs", '{"sonar": 1}']) == 2


def test_the_swapped_passage_opens_outside_the_changes_closure():
    # "passage_swap": the doorway shut, and a gap opened where the source had a wall, so far
    # from the change that no 3-step closure around the doorway reaches it (issue 19's case).
    from seapot.envs.minigrid import BLOCKING
    from seapot.envs.minigrid_cases import NEW_GAP
    from seapot.subspace import Reachability, closure

    source_env, target = build_case("passage_swap")
    assert source_env.layout.kinds[NEW_GAP] == BLOCKING and target.layout.ground[NEW_GAP]
    assert target.layout.kinds[DOORWAY] == BLOCKING and source_env.layout.ground[DOORWAY]
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    reach = Reachability.from_csr(source.reach_ptr, source.reach_next, source.n_states, source.n_actions)
    lay = target.layout
    gap = {lay.state(*NEW_GAP, d) for d in range(4)}
    for x in range(5, 9):  # every pose on the way to the doorway, along row 12
        for d in range(4):
            near = closure(reach, lay.state(x, 12, d), 3, np.array([LEFT, RIGHT, FORWARD]))
            assert not gap & set(near.tolist())
    assert (optimum(source_env), optimum(target)) == (6.0, 1.0)


@pytest.mark.parametrize("env_id", ["MiniGrid-FourRooms-v0", "MiniGrid-SimpleCrossingS9N1-v0",
                                    "MiniGrid-LavaGapS7-v0", "MiniGrid-LavaCrossingS9N1-v0",
                                    "MiniGrid-Empty-8x8-v0", "MiniGrid-DistShift1-v0",
                                    "MiniGrid-MultiRoom-N2-S4-v0"])
def test_minigrid_layouts_work_out_of_the_box(env_id):
    env = make(env_id)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    reward, steps, success = Driver(env, make_agent("seapot", env, source=source, seed=0), seed=0).run_episode()
    assert success and reward == optimum(env) and steps < env.base.max_steps
