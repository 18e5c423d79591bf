"""The model-transfer baseline: the source model patched where the target contradicts it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.exceptions import ConfigError
from seapot.registry import get_method, make_agent, parse_params
from seapot.source import SourceKnowledge

NAV = "voxelhome/HouseholdNav-v0"
BENCH = [(6, 8), (7, 8), (8, 8)]  # across the study's walkway, as in test_transfer


def _run(method, seed, episodes, cells=BENCH):
    source = SourceKnowledge.from_model(gym.make(NAV), np.random.default_rng(0))
    env = gym.make(NAV)
    for x, y in cells:
        env.unwrapped.world.place(x, y)
    agent = make_agent(method, env, source=source, seed=seed)
    driver = Driver(env, agent, seed=100 + seed)
    return [driver.run_episode() for _ in range(episodes)], agent


def test_registered_with_its_parameters():
    assert get_method("model_transfer").uses_source
    assert parse_params("model_transfer", {"gamma": 0.9}).gamma == 0.9
    with pytest.raises(ConfigError, match="gamma"):
        parse_params("model_transfer", {"gama": 0.9})
    with pytest.raises(ConfigError, match="gamma must be in"):
        parse_params("model_transfer", {"gamma": 1.0})


def test_first_episodes_complete_and_beat_no_transfer():
    transfer, scratch = [], []
    for seed in range(4):
        results, agent = _run("model_transfer", seed, episodes=3)
        assert all(done for _, _, done in results), results
        transfer.append(results[0][0])
        scratch.append(_run("rmax", seed, episodes=1)[0][0][0])
    assert np.mean(transfer) > np.mean(scratch) + 200, (transfer, scratch)


def test_bench_patches_only_pairs_that_bump_into_it():
    _, agent = _run("model_transfer", 0, episodes=20)
    u = gym.make(NAV).unwrapped
    s, a = np.nonzero(agent.patched)
    assert s.size > 0 and set(a.tolist()) <= {0}, a  # only "forward" can meet a bench
    x, y = u.state_cells(s).T
    near = np.abs(x[:, None] - np.array([c for c, _ in BENCH])).min(axis=1) + np.abs(y - 8)
    assert near.max() <= 1, list(zip(x, y))


def test_unchanged_world_plays_the_source_policy():
    results, agent = _run("model_transfer", 0, episodes=5, cells=[])
    assert not agent.patched.any()
    assert np.array_equal(agent.greedy_policy(), agent.policy)


def test_a_cell_turned_into_a_hole_is_learnt():
    # The same next state, now ending the episode: only `done` tells the change apart.
    source = SourceKnowledge.from_model(gym.make("FrozenLake-v1", is_slippery=False), np.random.default_rng(0))
    target = gym.make("FrozenLake-v1", is_slippery=False, desc=["SFFF", "FHFH", "FHFH", "FFFG"])
    agent = make_agent("model_transfer", target, source=source)
    driver = Driver(target, agent, seed=0)
    results = [driver.run_episode() for _ in range(6)]
    assert results[0][0] == 0.0  # the source route now runs into the new hole
    assert all(r == 1.0 for r, _, _ in results[-3:]), results


def test_the_unpatched_model_is_the_source_model():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    agent = make_agent("model_transfer", env, source=source)
    standable = source.tried().any(axis=1)
    assert np.allclose(agent.value[standable], source.value[standable], atol=1e-4)
    assert np.array_equal(agent.greedy_policy()[standable], source.source_policy[standable])
