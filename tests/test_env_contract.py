"""The env contract (seapot/envs/contract.py): what seapot reads from an env, through wrappers,
with one clear line for each missing piece; toy-text envs without ceremony."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401  (registers the envs)
from seapot.driver import Driver
from seapot.envs.contract import contract
from seapot.exceptions import ConfigError
from seapot.registry import make_agent
from seapot.source import SourceKnowledge

from scripted import Scripted


class Relabel(gym.Wrapper):
    """A wrapper that says one piece itself: the outermost layer wins."""

    navigation_actions = (0, 1)


def test_the_contract_reads_through_wrappers():
    house = gym.make("voxelhome/HouseholdNav-v0")
    wrapped = Relabel(gym.wrappers.RecordEpisodeStatistics(house))
    c, base = contract(wrapped), house.unwrapped
    assert c.n_states == base.n_states and c.task_slices == base.task_slices
    assert c.navigation_actions.tolist() == [0, 1]  # the wrapper's own
    assert contract(house).navigation_actions.tolist() == [int(a) for a in base.navigation_actions]
    assert c.task_actions.tolist() == [int(a) for a in base.task_actions]
    assert c.step_reward == base.step_reward and c.max_steps == base.max_steps
    assert c.sensor.key == "distance" and c.sensor.noise == base.sensor_noise
    states = np.arange(0, base.n_states, 7)
    assert np.array_equal(c.sensor.readings(states)[:, 0], base.true_distance(states))
    assert np.array_equal(c.model().next_state, base.transition_table().next_state)
    # Source knowledge from the wrapped env is the same as from the bare one.
    a = SourceKnowledge.from_model(wrapped, np.random.default_rng(0))
    b = SourceKnowledge.from_model(house, np.random.default_rng(0))
    assert np.array_equal(a.sensor_values, b.sensor_values) and np.array_equal(a.reach_next, b.reach_next)


def test_new_ground_is_what_the_env_cannot_stand_in():
    house = gym.make("voxelhome/HouseholdNav-v0")
    base = house.unwrapped
    standable = contract(house).standable()
    cells = base.state_cells(np.arange(base.n_states))
    assert np.array_equal(standable, ~base.world.blocked[cells[:, 0], cells[:, 1]])
    assert 0 < standable.sum() < base.n_states
    k = SourceKnowledge.from_model(house, np.random.default_rng(0))
    assert np.array_equal(k.tried().any(axis=1), standable)  # walls: empty rows
    lake = gym.make("FrozenLake-v1")
    assert contract(lake).standable().all()  # an env that does not say: every state


@pytest.mark.parametrize("env, piece", [
    (lambda: gym.make("CartPole-v1"), "discrete state"),
    (lambda: gym.make("MountainCarContinuous-v0"), "Discrete action space"),
])
def test_a_missing_piece_is_one_line_naming_it(env, piece):
    with pytest.raises(ConfigError, match=piece) as err:
        Driver(env(), Scripted([0]))
    assert "\n" not in str(err.value)


class NoModel(gym.Env):
    """A discrete env with no model and no simulator: only R-MAX can learn its source."""

    observation_space, action_space = gym.spaces.Discrete(3), gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return 0, {}

    def step(self, action):
        return 0, 0.0, False, False, {}


class VectorNoInfo(NoModel):
    """Says it has a vector sensor but does not report the readings."""

    def sensor_readings(self, states):
        return np.zeros((len(states), 2))


def test_no_model_says_how_to_get_a_source():
    with pytest.raises(ConfigError, match="learn-source") as err:
        SourceKnowledge.from_model(NoModel(), np.random.default_rng(0))
    assert "\n" not in str(err.value) and "transition_table" in str(err.value)
    assert contract(NoModel()).source_kind == "learn"
    assert contract(gym.make("FrozenLake-v1")).source_kind == "model"


def test_a_state_count_without_the_state_in_info_is_one_line():
    house = gym.make("voxelhome/HouseholdNav-v0")
    with pytest.raises(ConfigError, match="info has no 'state'") as err:
        contract(house).adapter({"distance": 1.0})
    assert "\n" not in str(err.value)


def test_a_vector_sensor_without_its_reading_is_one_line():
    env = VectorNoInfo()
    adapter = contract(env).adapter()
    with pytest.raises(ConfigError, match="'sensor'") as err:
        adapter.features(*env.reset())
    assert "\n" not in str(err.value)


def _success(env, actions, seed=0):
    return Driver(env, Scripted(actions), seed=seed).run_episode()


def test_a_hole_is_a_failure_and_the_goal_a_success():
    lake = gym.make("FrozenLake-v1", is_slippery=False)  # 4x4: S F F F / F H F H / ...
    DOWN, RIGHT = 1, 2
    assert _success(lake, [DOWN, RIGHT])[2] is False  # (1, 1) is a hole: the episode ends there
    assert _success(lake, [RIGHT, RIGHT, DOWN, DOWN, DOWN, RIGHT])[2] is True


def test_the_cliff_is_a_failure_though_the_episode_goes_on():
    cliff = gym.make("CliffWalking-v1")
    UP, RIGHT, DOWN = 0, 1, 2
    safe = [UP] + [RIGHT] * 11 + [DOWN]
    assert _success(cliff, safe)[2] is True
    fall = [RIGHT] + safe  # into the cliff, back to the start, then the safe way
    reward, steps, success = _success(cliff, fall)
    assert steps == len(fall) and reward == -100 - len(safe) and success is False
    # Taxi ends only on a correct drop-off: ending is success.
    assert contract(gym.make("Taxi-v4")).goal_mask() is None


@pytest.mark.parametrize("name, kwargs", [
    ("FrozenLake-v1", {"is_slippery": False}),
    ("Taxi-v4", {}),
    ("CliffWalking-v1", {}),
])
def test_toy_text_is_one_make_agent_call(name, kwargs):
    env = gym.make(name, **kwargs)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    agent = make_agent("seapot", env, source=source, seed=0)
    results = [Driver(env, agent, seed=s).run_episode() for s in range(5)]
    assert all(success for _, _, success in results), results
    if name == "Taxi-v4":
        assert list(agent.actions) == [0, 1, 2, 3]  # moving; pick up and drop off end a sub-space
    if name == "CliffWalking-v1":
        assert all(r == -13 for r, _, _ in results)  # the optimum: along the cliff's edge
