"""Issue 12, part A: every baseline uses the task's actions, starts Q by one rule, and PPR's
upsilon and reward shaping's traces do what their docstrings say."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.baselines.common import initial_value, task_actions
from seapot.baselines.ppr import PPRAgent, PPRConfig, expected_episode_length, horizon_upsilon
from seapot.baselines.qtable import QTable
from seapot.baselines.reward_shaping import RewardShapingAgent, RewardShapingConfig
from seapot.driver import Driver
from seapot.mdp import TabularMDP
from seapot.registry import make_agent
from seapot.source import SourceKnowledge

NAV = "voxelhome/TaxiNav-v0"  # navigation: pick up and put down are always invalid
PICK = "voxelhome/Taxi-v0"  # pick-and-place on the same grid
PICK_UP, PUT_DOWN = 3, 4
LEARNERS = {"rmax": {}, "ppr": {"epsilon": 1.0}, "rs": {"epsilon": 1.0}, "dyna-q": {"epsilon": 1.0}}
EVERY = {**LEARNERS, "ppr-default": {}, "rs-default": {}, "dyna-q-default": {}, "bpr": {},
         "model_transfer": {}, "source": {}}


def _actions_taken(env, agent, episodes: int, seed: int = 0, max_steps: int = 400) -> list[int]:
    driver = Driver(env, agent, seed=seed)
    taken = []
    for _ in range(episodes):
        driver.reset()
        for _ in range(max_steps):
            taken.append(driver.step().action)
            if driver.done:
                break
    return taken


def _method(name: str) -> str:
    return name.removesuffix("-default")


def test_voxelhome_says_which_actions_its_task_uses():
    assert tuple(gym.make(NAV).unwrapped.task_actions) == (0, 1, 2)
    assert tuple(gym.make(PICK).unwrapped.task_actions) == (0, 1, 2, 3, 4)
    assert task_actions(gym.make(NAV)).tolist() == [0, 1, 2]
    assert task_actions(gym.make("FrozenLake-v1")).tolist() == [0, 1, 2, 3]  # a plain env: all


@pytest.mark.parametrize("name", sorted(EVERY))
def test_no_baseline_picks_up_or_puts_down_in_a_navigation_task(name):
    env = gym.make(NAV)
    agent = make_agent(_method(name), env, seed=0, **EVERY[name])
    taken = _actions_taken(env, agent, episodes=4)
    assert len(taken) > 50
    assert PICK_UP not in taken and PUT_DOWN not in taken


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_pick_and_place_still_lets_learners_pick_up_and_put_down(name):
    env = gym.make(PICK)
    agent = make_agent(name, env, seed=0, **LEARNERS[name])
    taken = _actions_taken(env, agent, episodes=3)
    assert PICK_UP in taken and PUT_DOWN in taken


def test_model_transfer_plans_with_the_task_actions_only():
    nav = make_agent("model_transfer", gym.make(NAV), seed=0)
    assert np.isneginf(nav.arrays.rsa[:, [PICK_UP, PUT_DOWN]]).all()
    assert np.isfinite(nav.arrays.rsa[:, :3]).any()
    pick = make_agent("model_transfer", gym.make(PICK), seed=0)
    assert np.isfinite(pick.arrays.rsa[:, [PICK_UP, PUT_DOWN]]).any()


def test_q_table_never_chooses_or_backs_up_an_action_outside_the_set():
    table = QTable(4, 5, alpha=0.5, gamma=0.9, q0=-20.0, actions=np.array([0, 1, 2]))
    rng = np.random.default_rng(0)
    chosen = {table.epsilon_greedy(int(rng.integers(4)), 1.0, rng) for _ in range(300)}
    chosen |= {table.epsilon_greedy(s, 0.0, rng) for s in range(4) for _ in range(30)}
    assert chosen == {0, 1, 2}
    table.update(0, 1, -1.0, 2, False)
    assert table.q[0, 1] == pytest.approx(-20.0 + 0.5 * (-1.0 + 0.9 * -20.0 + 20.0))
    assert set(table.policy().tolist()) <= {0, 1, 2}


def test_ppr_acts_on_its_own_q_where_the_past_action_is_not_a_task_action():
    library = np.full((1, 6), PICK_UP)  # a past policy that always picks up
    library[0, 0] = 1
    agent = PPRAgent(6, 5, library, PPRConfig(upsilon=1.0, q0=-20.0, epsilon=0.0, selection="reuse"),
                     np.random.default_rng(0), actions=np.array([0, 1, 2]))
    agent.begin_episode(0, np.zeros(0), 0)
    assert agent.act(0) == 1 and agent.mode == "source"
    assert all(agent.act(s) in (0, 1, 2) and agent.mode == "learn" for s in range(1, 6))


# ---- initial values --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ppr", "rs", "dyna-q"])
def test_q_learning_baselines_start_at_the_value_of_never_finishing(name):
    env = gym.make(PICK)
    assert initial_value(env, 0.95) == pytest.approx(-20.0)
    agent = make_agent(name, env, seed=0)
    assert np.all(agent.table.q == pytest.approx(-20.0))
    assert agent.config.q0 == pytest.approx(-20.0)
    assert np.all(make_agent(name, env, seed=0, q0=0.0).table.q == 0.0)
    assert np.all(make_agent(name, env, seed=0, gamma=0.9).table.q == pytest.approx(-10.0))
    lake = make_agent(name, gym.make("FrozenLake-v1"), seed=0)  # no step reward declared: 0
    assert np.all(lake.table.q == 0.0)


@pytest.mark.parametrize("name", ["ppr", "rs", "dyna-q"])
def test_the_q0_rule_stops_learners_trying_invalid_actions_everywhere(name):
    # Greedy learners (epsilon 0) on pick-and-place, where pick up / put down are task actions
    # but invalid in most states: Q0 = 0 keeps drawing them back to invalid pairs (each untried
    # or little-tried pair looks better than the -1 steps they know); the rule does not.
    env = gym.make(PICK)
    tries = {}
    for label, params in (("rule", {}), ("zero", {"q0": 0.0})):
        count: dict[tuple[int, int, int], int] = {}
        for seed in range(2):
            driver = Driver(env, make_agent(name, env, seed=seed, epsilon=0.0, **params), seed=seed)
            for _ in range(10):
                driver.reset()
                while not driver.done:
                    step = driver.step()
                    if step.reward == -10.0:
                        key = (seed, step.state, step.action)
                        count[key] = count.get(key, 0) + 1
        tries[label] = count
    total = {label: sum(c.values()) for label, c in tries.items()}
    assert total["rule"] < 0.85 * total["zero"], total
    if name != "rs":  # shaping and traces can push a move below Q0; the others never retry
        assert max(tries["rule"].values()) == 1


# ---- PPR's upsilon from the horizon ---------------------------------------------------------


def test_expected_episode_length_matches_simulation():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    mdp: TabularMDP = source.as_mdp()
    start = np.zeros(mdp.n_states)
    start[[5, 40, 77]] = 1 / 3
    exact = expected_episode_length(mdp, source.source_policy, start, cap=250)
    rng = np.random.default_rng(1)
    lengths = []
    for _ in range(3000):
        s, n = int(rng.choice(mdp.n_states, p=start)), 0
        while n < 250:
            s, _, done = mdp.sample(s, int(source.source_policy[s]), rng)
            n += 1
            if done:
                break
        lengths.append(n)
    assert exact == pytest.approx(np.mean(lengths), abs=4 * np.std(lengths) / np.sqrt(len(lengths)))
    stuck = np.zeros(mdp.n_states, np.int64) + 1  # turning left forever never ends
    assert expected_episode_length(mdp, stuck, start, cap=37) == pytest.approx(37.0)


def test_ppr_upsilon_comes_from_the_source_horizon_unless_given():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    upsilon, h = horizon_upsilon(env, source)
    assert 5 < h < 20  # the 10 x 10 taxi grid
    assert upsilon ** (h * (h - 1) / 2) == pytest.approx(0.5)
    assert make_agent("ppr", env, source=source, seed=0).config.upsilon == pytest.approx(upsilon)
    assert make_agent("ppr", env, source=source, seed=0, upsilon=0.95).config.upsilon == 0.95
    big = gym.make("voxelhome/Household-v0")
    assert horizon_upsilon(big, SourceKnowledge.from_model(big, np.random.default_rng(0)))[1] > 3 * h


# ---- reward shaping's eligibility traces ----------------------------------------------------


class _OneStepSarsa(RewardShapingAgent):
    """The learner before traces (commit 4e7147a), verbatim: the reference for lambda = 0."""

    def _learn(self, s, a, r, s2, a2):
        c = self.config
        phi_sa = self.phi[s, a]
        phi_next = 0.0 if a2 is None else self.phi[s2, a2]
        self.phi[s, a] = phi_sa + c.beta * (-self.advice(s, a) + c.gamma * phi_next - phi_sa)
        if a2 is not None and (s2, a2) == (s, a):
            phi_next = self.phi[s, a]
        shaping = c.gamma * phi_next - phi_sa
        q = self.table.q
        target = r + shaping + (0.0 if a2 is None else c.gamma * q[s2, a2])
        q[s, a] += c.alpha * (target - q[s, a])


@pytest.mark.parametrize("q0", [-20.0, 0.0])
def test_lambda_zero_is_the_one_step_learner_exactly(q0):
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    runs = []
    for cls in (RewardShapingAgent, _OneStepSarsa):
        config = RewardShapingConfig(lam=0.0, q0=q0)
        agent = cls(100, 5, source.source_policy, config, np.random.default_rng(3), task_actions(env))
        driver = Driver(env, agent, seed=3)
        runs.append(([driver.run_episode() for _ in range(30)], agent.table.q.copy(), agent.phi.copy()))
    (res_a, q_a, phi_a), (res_b, q_b, phi_b) = runs
    assert res_a == res_b
    assert np.array_equal(q_a, q_b) and np.array_equal(phi_a, phi_b)
    assert not np.all(q_a[:, :3] == q0)


def _chain(lam: float, states: list[int], reward_at_end: float = 20.0) -> RewardShapingAgent:
    """One episode through `states` (any action leads to the next listed state), then the goal."""
    config = RewardShapingConfig(lam=lam, q0=-20.0, scale=0.0, epsilon=0.0, alpha=0.5)
    agent = RewardShapingAgent(10, 1, np.zeros(10, np.int64), config, np.random.default_rng(0))
    agent.begin_episode(states[0], np.zeros(0), 0)
    taken = []
    for s, s2 in zip(states, states[1:]):
        a = agent.act(s)
        taken.append((s, a))
        agent.observe(s, a, -1.0, s2, np.zeros(0), False)
    a = agent.act(states[-1])
    taken.append((states[-1], a))
    agent.observe(states[-1], a, reward_at_end, 9, np.zeros(0), True)
    return agent, taken


def test_traces_carry_the_goal_back_along_the_episode():
    # q0 = -20 is the fixed point of a -1 step, so without traces only the last pair learns.
    one, taken = _chain(0.0, [0, 1, 2, 3, 4])
    changed = one.table.q != -20.0
    assert changed.sum() == 1 and changed[taken[-1]]
    lam, taken = _chain(0.9, [0, 1, 2, 3, 4])
    delta = 20.0 - (-20.0)
    for k, (s, a) in enumerate(reversed(taken)):
        assert lam.table.q[s, a] == pytest.approx(-20.0 + 0.5 * delta * (0.95 * 0.9) ** k)
    assert lam.trace_pairs.size == 0  # the episode ended: no trace survives it


def test_traces_are_replacing_and_sparse():
    agent, taken = _chain(0.9, [0, 5, 5, 5, 1])  # three visits of the pair (5, 0)
    pair = taken[1]
    assert pair == taken[2] == taken[3] == (5, 0)
    delta = 40.0
    # replacing: the pair's trace at the goal is (gamma lambda)^1, from its last visit
    assert agent.table.q[pair] == pytest.approx(-20.0 + 0.5 * delta * 0.95 * 0.9)
    config = RewardShapingConfig(lam=0.9, q0=-20.0, epsilon=1.0)
    agent = RewardShapingAgent(500, 3, np.zeros(500, np.int64), config, np.random.default_rng(0))
    agent.begin_episode(0, np.zeros(0), 0)
    rng = np.random.default_rng(1)
    s = 0
    most = 0
    for _ in range(400):
        a = agent.act(s)
        s2 = int(rng.integers(500))
        agent.observe(s, a, -1.0, s2, np.zeros(0), False)
        most = max(most, agent.trace_pairs.size)
        s = s2
    bound = int(np.ceil(np.log(config.trace_min) / np.log(config.gamma * config.lam))) + 1
    assert 20 < most <= bound


def test_a_truncated_episode_leaves_no_trace_in_the_next():
    config = RewardShapingConfig(lam=0.9, q0=-20.0)
    agent = RewardShapingAgent(10, 3, np.zeros(10, np.int64), config, np.random.default_rng(0))
    agent.begin_episode(0, np.zeros(0), 0)
    for s in range(5):
        agent.observe(s, agent.act(s), -1.0, s + 1, np.zeros(0), False)
    assert agent.trace_pairs.size > 0
    agent.begin_episode(0, np.zeros(0), 1)
    assert agent.trace_pairs.size == 0 and agent.traces.size == 0


class _DenseTraces(RewardShapingAgent):
    """SARSA(lambda) with a full (S, A) trace table: the reference for the sparse traces."""

    def begin_episode(self, state, features, episode):
        super().begin_episode(state, features, episode)
        self.e = np.zeros_like(self.table.q)

    def _credit(self, pair, delta, done):
        c, e, q = self.config, self.e.reshape(-1), self.table.q.reshape(-1)
        e[pair] = 1.0  # replacing
        live = e > 0
        q[live] += (c.alpha * delta) * e[live]
        e *= 0.0 if done else c.gamma * c.lam


def test_sparse_traces_are_sarsa_lambda_with_a_full_trace_table():
    env = gym.make(NAV)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    runs = []
    for cls in (RewardShapingAgent, _DenseTraces):
        config = RewardShapingConfig(lam=0.9, q0=-20.0, trace_min=1e-300)  # nothing dropped
        agent = cls(100, 5, source.source_policy, config, np.random.default_rng(3), task_actions(env))
        driver = Driver(env, agent, seed=3)
        runs.append(([driver.run_episode() for _ in range(30)], agent.table.q.copy()))
    assert runs[0][0] == runs[1][0]
    assert np.array_equal(runs[0][1], runs[1][1])
