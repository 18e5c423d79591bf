"""R-MAX explores optimistically, replans locally, and learns Taxi and the household."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401  (registers the environments)
from seapot import planning
from seapot.envs.contract import make_adapter
from seapot.exceptions import ConfigError
from seapot.mdp import TabularMDP, evaluate_policy, solve
from seapot.rmax import RMaxAgent, RMaxConfig, run_episode


def learn(env, config, episodes, seed):
    adapter = make_adapter(env)
    agent = RMaxAgent(adapter.n_states, adapter.n_actions, config)
    rng = np.random.default_rng(seed)
    returns = [run_episode(env, agent, adapter, rng).total_reward for _ in range(episodes)]
    return agent, returns


def test_taxi_v4_reaches_the_optimal_return():
    env = gym.make("Taxi-v4")
    agent, _ = learn(env, RMaxConfig(m=1), episodes=100, seed=0)
    true = TabularMDP.from_gymnasium_env(env)
    start, horizon = env.unwrapped.initial_state_distrib, env.spec.max_episode_steps
    best = evaluate_policy(true, solve(true).policy, start, horizon)
    got = evaluate_policy(true, agent.greedy_policy(), start, horizon)
    assert best > 7.0
    assert got >= best - 0.05 * abs(best)


def test_household_reaches_the_optimal_return():
    # The household slips 20% of the time: with m = 1 a pair is judged on one sample, and a
    # pair whose one outcome was a slip is avoided and never retried (about 45% below optimal
    # here); m = 5 gives estimates good enough for the greedy policy.
    env = gym.make("voxelhome/Household-v0")
    agent, _ = learn(env, RMaxConfig(m=5), episodes=500, seed=0)
    true = TabularMDP.from_transition_table(env.unwrapped.transition_table())
    start = np.zeros(true.n_states)
    for i in range(1000):  # the start distribution, sampled from the env's own resets
        start[env.reset(seed=10_000 + i)[1]["state"]] += 1.0
    start /= start.sum()
    horizon = env.unwrapped.max_steps
    best = evaluate_policy(true, solve(true).policy, start, horizon)
    got = evaluate_policy(true, agent.greedy_policy(), start, horizon)
    assert -40 < best < -20
    assert got >= best - 0.05 * abs(best)


def test_local_replanning_matches_a_full_solve():
    env = gym.make("voxelhome/Taxi-v0")
    config = RMaxConfig(m=1, sweep_threshold=1e-3)
    agent, _ = learn(env, config, episodes=15, seed=3)
    assert 0 < agent.n_known < agent.known.size  # mid-exploration: optimism still in play
    exact, _ = planning.value_iteration(agent.arrays, gamma=config.gamma, tol=1e-9)
    bound = config.gamma * config.sweep_threshold / (1 - config.gamma)
    assert np.abs(agent.value - exact).max() <= bound
    assert np.abs(exact - config.v_max).max() > 100  # values did move away from V_max


def test_unknown_pairs_are_worth_v_max_and_ties_are_seeded():
    agent = RMaxAgent(10, 4, RMaxConfig(gamma=0.9, r_max=2.0))
    assert np.allclose(agent.q(3), 20.0)
    picks = [agent.act(3, np.random.default_rng(s)) for s in range(40)]
    assert set(picks) == {0, 1, 2, 3}
    assert picks == [agent.act(3, np.random.default_rng(s)) for s in range(40)]


def test_a_pair_becomes_known_after_m_visits():
    agent = RMaxAgent(4, 2, RMaxConfig(m=3))
    flags = [agent.observe(0, 1, -1.0, 2, False) for _ in range(5)]
    assert flags == [False, False, True, False, False]
    assert agent.known[0, 1] and not agent.known[0, 0]
    assert agent.q(0)[1] < agent.q(0)[0] == agent.config.v_max


def test_same_seed_same_run():
    env = gym.make("voxelhome/Taxi-v0")
    _, a = learn(env, RMaxConfig(), episodes=5, seed=9)
    _, b = learn(env, RMaxConfig(), episodes=5, seed=9)
    _, c = learn(env, RMaxConfig(), episodes=5, seed=10)
    assert a == b != c


def corridor(n=9, slip=0.1):
    """States 0..n-1 on a line, actions left/right/stay (a move stays put w.p. slip); -1 a step."""
    nxt = np.zeros((n, 3, 2), np.int64)
    prob = np.zeros((n, 3, 2))
    for s in range(n):
        for a, step in enumerate((-1, 1, 0)):
            nxt[s, a] = [min(max(s + step, 0), n - 1), s]
            prob[s, a] = [1.0 - slip, slip] if step else [1.0, 0.0]
    return TabularMDP(nxt, prob, np.full(prob.shape, -1.0), np.zeros(prob.shape, bool))


def explore_subspace(agent, true, start, rng, episodes=30, max_steps=200):
    """R-MAX on a sub-space: episodes end on entering a terminal (goal) state."""
    reached = []
    for _ in range(episodes):
        s = start
        for _ in range(max_steps):
            a = agent.act(s, rng)
            s2, r, done = true.sample(s, a, rng)
            goal = bool(agent.pinned[s2])
            agent.observe(s, a, r, s2, done)
            s = s2
            if goal or done:
                reached.append(s2)
                break
    return reached


@pytest.mark.parametrize("left, right, winner", [(10.0, 0.0, 0), (0.0, 10.0, 8)])
@pytest.mark.parametrize("slip, m", [(0.0, 1), (0.1, 8)])
def test_subspace_goals_are_ordered_by_terminal_rewards(left, right, winner, slip, m):
    true = corridor(slip=slip)
    agent = RMaxAgent(9, 3, RMaxConfig(gamma=0.95, r_max=1.0, m=m),
                      terminal_states=np.array([0, 8]), terminal_rewards=np.array([left, right]))
    rng = np.random.default_rng(0)
    reached = explore_subspace(agent, true, start=4, rng=rng)
    assert reached[-10:] == [winner] * 10  # Lemma 3.7: the preferred local goal wins
    assert agent.value[0] == agent.value[8] == 0.0  # goals are never backed up
    assert agent.greedy_policy()[4] == (0 if winner == 0 else 1)


def test_forbidden_actions_are_never_taken():
    true = corridor()
    mask = np.array([False, True, True])  # no moving left
    agent = RMaxAgent(9, 3, RMaxConfig(r_max=1.0), action_mask=mask,
                      terminal_states=np.array([8]), terminal_rewards=np.array([5.0]))
    rng = np.random.default_rng(1)
    taken = set()
    s = 0
    for _ in range(300):
        a = agent.act(s, rng)
        taken.add(a)
        s2, r, done = true.sample(s, a, rng)
        agent.observe(s, a, r, s2, done)
        s = 0 if s2 == 8 else s2
    assert taken == {1, 2}
    assert np.all(agent.q_table()[:, 0] == -np.inf)


@pytest.mark.parametrize("refresh, due", [
    ("every", [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]),
    ("doubling", [1, 2, 4, 5, 8]),  # visits 1, 2, 4, 8, and visit 5's outcome, never met before
])
def test_a_known_pair_reaches_the_plan_at_each_visit_or_when_its_count_doubles(refresh, due):
    agent = RMaxAgent(4, 2, RMaxConfig(m=1, refresh=refresh))
    refreshed = []
    for visit in range(1, 11):
        agent.observe(0, 1, -1.0, 3 if visit == 5 else 2, False)
        if agent.last_backups > 0:  # replanned: a refresh always backs its own state up
            refreshed.append(visit)
            m = agent.model
            assert np.array_equal(agent.arrays.cont[0, 1, :2], m.count[0, 1, :2] / m.total[0, 1])
    assert refreshed == due
    # outcome 3, met once, as the plan last saw it: at visit 8 (of 8), or at visit 10 (of 10)
    assert agent.arrays.cont[0, 1, 1] == (1 / 8 if refresh == "doubling" else 1 / 10)


def test_doubling_counts_in_multiples_of_m():
    from seapot.rmax import _refresh_due

    assert [v for v in range(1, 20) if _refresh_due(v, False, 2, True)] == [2, 4, 8, 16]
    assert [v for v in range(1, 20) if _refresh_due(v, False, 3, True)] == [3, 6, 12]
    assert _refresh_due(7, True, 3, True) and _refresh_due(7, False, 3, False)


def test_config_errors():
    with pytest.raises(ConfigError, match="refresh"):
        RMaxConfig(refresh="sometimes")
    with pytest.raises(ConfigError, match="m"):
        RMaxConfig(m=0)
    with pytest.raises(ConfigError, match="gamma"):
        RMaxConfig(gamma=1.0)
    with pytest.raises(ConfigError, match="action_mask"):
        RMaxAgent(5, 3, action_mask=np.ones(4, bool))


def test_adapter_picks_where_the_state_comes_from():
    from seapot.adapter import DiscreteObsAdapter, InfoStateAdapter

    taxi = gym.make("Taxi-v4")
    adapter = make_adapter(taxi)
    obs, info = taxi.reset(seed=0)
    assert isinstance(adapter, DiscreteObsAdapter) and adapter.n_states == 500
    assert adapter.state(obs, info) == obs and adapter.features(obs, info).size == 0
    house = gym.make("voxelhome/Taxi-v0")
    obs, info = house.reset(seed=0)
    adapter = make_adapter(house, info)
    assert isinstance(adapter, InfoStateAdapter) and adapter.n_states == 2000
    assert adapter.state(obs, info) == info["state"]
    assert adapter.features(obs, info).tolist() == [info["distance"]]
    with pytest.raises(ConfigError, match="discrete state"):
        make_adapter(gym.make("CartPole-v1"))
