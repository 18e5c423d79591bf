"""The baselines (PPR, BPR, reward shaping, Dyna-Q) each learn or pick right on tiny tasks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.baselines.library import PolicyLibrary, busiest_cells, variant_env
from seapot.driver import Driver
from seapot.exceptions import ConfigError
from seapot.mdp import TabularMDP, solve
from seapot.policy_evaluation import return_moments, start_distribution
from seapot.registry import make_agent, method_names, parse_params
from seapot.source import SourceKnowledge

NAV = "voxelhome/TaxiNav-v0"  # 100 states: the taxi grid, navigate to the blue stand


def _exact(env):
    mdp = TabularMDP.from_transition_table(env.unwrapped.transition_table())
    start = start_distribution(variant_env(env, []), 1024)
    return mdp, start, env.unwrapped.max_steps


def _score(env, policy) -> float:
    mdp, start, horizon = _exact(env)
    return return_moments(mdp, policy, start, horizon)[0]


def _run(agent, env, episodes, seed=0):
    driver = Driver(env, agent, seed=seed)
    return [driver.run_episode() for _ in range(episodes)]


def test_baselines_are_registered():
    for name in ("ppr", "bpr", "rs", "dyna-q"):
        assert name in method_names()
    assert {"seapot", "rmax", "source"} <= set(method_names())
    with pytest.raises(ConfigError, match="planning_steps"):
        parse_params("dyna-q", {"planing_steps": 5})
    with pytest.raises(ConfigError, match="psi"):
        parse_params("ppr", {"psi": 1.5})


def test_dyna_q_learns_the_tiny_task_from_scratch():
    env = gym.make(NAV)
    agent = make_agent("dyna-q", env, seed=0)
    results = _run(agent, env, 60)
    mdp, start, horizon = _exact(env)
    optimal = return_moments(mdp, solve(mdp).policy, start, horizon)[0]
    learned = _score(env, agent.greedy_policy())
    never = return_moments(mdp, np.zeros(mdp.n_states, np.int64), start, horizon)[0]  # always "forward"
    assert learned > optimal - 6.0 and learned > never + 100, (learned, optimal, never)
    assert np.mean([r for r, _, _ in results[-10:]]) > np.mean([r for r, _, _ in results[:3]])


def test_more_planning_learns_faster():
    env = gym.make(NAV)
    totals = {}
    for n in (0, 50):
        total = 0.0
        for seed in range(3):
            agent = make_agent("dyna-q", env, seed=seed, planning_steps=n)
            total += sum(r for r, _, _ in _run(agent, env, 8, seed=seed))
        totals[n] = total
    assert totals[50] > totals[0], totals


def test_ppr_reuses_a_good_source_policy_and_learns_from_it():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    reuse = make_agent("ppr", env, source=source, seed=0, selection="reuse")
    alone = make_agent("ppr", env, source=source, seed=0, psi=0.0)  # never follows the source
    r_reuse = [r for r, _, _ in _run(reuse, env, 15)]
    r_alone = [r for r, _, _ in _run(alone, env, 15)]
    assert np.mean(r_reuse[:5]) > np.mean(r_alone[:5]) + 50
    prq = make_agent("ppr", env, source=source, seed=0)
    rewards = [r for r, _, _ in _run(prq, env, 100)]
    assert prq.uses[0] > prq.uses[1], "PRQ-learning comes to prefer reusing the (optimal) source policy"
    mdp, start, horizon = _exact(env)
    optimal = return_moments(mdp, solve(mdp).policy, start, horizon)[0]
    assert np.mean(rewards[-20:]) > max(np.mean(rewards[:10]), optimal - 10), (rewards[:10], optimal)


def test_reward_shaping_learns_the_tiny_task():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    agent = make_agent("rs", env, source=source, seed=0)
    rewards = [r for r, _, _ in _run(agent, env, 100)]
    assert np.mean(rewards[-20:]) > np.mean(rewards[:10]) + 20, (rewards[:10], rewards[-20:])
    assert np.mean(rewards[-20:]) > -40


def test_shaping_pulls_towards_the_source_policy_early():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    first_shaped = first_plain = 0.0
    for seed in range(4):  # one seed's first episodes are too noisy to compare
        shaped = make_agent("rs", env, source=source, seed=seed)
        unshaped = make_agent("rs", env, source=source, seed=seed, scale=0.0)
        first_shaped += sum(r for r, _, _ in _run(shaped, env, 10, seed=seed))
        first_plain += sum(r for r, _, _ in _run(unshaped, env, 10, seed=seed))
    assert first_shaped > first_plain + 200, (first_shaped, first_plain)


def test_return_moments_match_simulation():
    env = gym.make(NAV)
    mdp, start, horizon = _exact(env)
    policy = solve(mdp).policy
    mean, std = return_moments(mdp, policy, start, horizon)
    rng = np.random.default_rng(0)
    sims = []
    for _ in range(3000):
        s, total = int(rng.choice(start.size, p=start)), 0.0
        for _ in range(horizon):
            s, r, done = mdp.sample(s, int(policy[s]), rng)
            total += r
            if done:
                break
        sims.append(total)
    assert abs(np.mean(sims) - mean) < 4 * std / np.sqrt(len(sims)) + 0.05
    assert abs(np.std(sims) - std) < 0.1 * std


def _library(env):
    cells = [(1, 1), (3, 1), (4, 1)]
    tasks = [("T1", variant_env(env, []))] + [(f"L{i}", variant_env(env, [c])) for i, c in enumerate(cells)]
    return PolicyLibrary.build(tasks, env.unwrapped.max_steps), cells


def test_bpr_identifies_a_library_task_and_uses_its_policy():
    env = gym.make(NAV)
    library, cells = _library(env)
    assert library.mean.shape == (4, 4)
    assert np.all(np.diag(library.mean) >= library.mean.max(axis=1) - 1e-6), "each task's own policy is best"
    target = variant_env(env, [cells[2]])  # library task L2
    agent = make_agent("bpr", target, source=library, seed=0)
    _run(agent, target, 25)
    assert int(np.argmax(agent.belief)) == 3
    assert agent.choices[-5:] == [3] * 5


def test_bpr_cannot_learn_a_task_outside_its_library():
    env = gym.make(NAV)
    library, _ = _library(env)
    target = variant_env(env, [(1, 1), (4, 1)])  # two of the library's changes at once: not in it
    agent = make_agent("bpr", target, source=library, seed=0)
    _run(agent, target, 10)
    mdp, start, horizon = _exact(target)
    optimal = return_moments(mdp, solve(mdp).policy, start, horizon)[0]
    best_in_library = max(return_moments(mdp, p, start, horizon)[0] for p in library.policies)
    assert best_in_library < optimal - 5
    assert _score(target, agent.greedy_policy()) <= best_in_library + 1e-9


def test_default_library_is_built_around_the_env():
    env = gym.make(NAV)
    agent = make_agent("bpr", env, seed=0, library_size=3)
    assert agent.library.size == 3
    cells = busiest_cells(env, solve(_exact(env)[0]).policy, _exact(env)[1])
    assert cells and all(not env.unwrapped.world.blocked[x, y] for x, y in cells)
