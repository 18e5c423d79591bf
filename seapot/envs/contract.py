"""The env contract: everything SEAPoT and the baselines read from an environment, in one place.

seapot plans over state indices and watches sensor readings; a Gymnasium env speaks in
observations. `contract(env)` reads, once, what an env says about itself, looking through its
`gymnasium.Wrapper` chain (outermost first, so a wrapper may add or override a piece), and
answers every question the agents ask. No other module reads an env's attributes.
docs/envs.md lists the pieces; each is an attribute or method of the env or of a wrapper:

- state index: `n_states` with `info["state"]`, or a `Discrete` observation space.
- sensor (optional): `sensor_readings(states) -> (k, F)` with `info["sensor"]` (a vector), or
  the scalar case `true_distance(states) -> (k,)` with `info["distance"]`; `sensor_noise`
  (std of the readings' noise) and `sensor_range` (their cap).
- source model (optional): `transition_table()` (arrays next_state, prob, reward, done of
  shape (S, A, K)), a toy-text `P`, or a simulator: `restore(state)` puts the env in a state,
  and the contract steps every action from every standable state. Without one, learn the
  source with R-MAX (`seapot learn-source`).
- `navigation_actions` (A' of a sub-space), `task_actions` (the actions the task can use),
  `task_slices`, `step_reward`, `max_steps`.
- new ground: `standable_states() -> bool (S,)`, the states an agent can stand and act in
  (walls, lava, the goal are not); without it, every state.
- success: `info["success"]` / `info["hazard"]` where the env reports them, else
  `goal_states` (ending anywhere else is a failure), else every termination succeeds.
- geometry for the manhattan potential (optional): `state_cells(states)`, `goal_cell(state)`.

Toy-text envs (FrozenLake, Taxi, CliffWalking) need none of this: `seapot.envs.toytext`
supplies their goal states, step rewards and navigation actions.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from gymnasium import spaces

from seapot.envs.wrappers import _MISSING, find, wrapper_chain  # noqa: F401 (find, wrapper_chain: seapot.envs's)
from seapot.exceptions import ConfigError

def _spec(env: Any) -> Any:
    """The env's spec, read off the base env (a wrapper's `spec` deep-copies its kwargs)."""
    return getattr(getattr(env, "unwrapped", env), "spec", None)


def _env_name(env: Any) -> str:
    spec = _spec(env)
    return spec.id if spec is not None and getattr(spec, "id", None) else type(getattr(env, "unwrapped", env)).__name__


class Sensor:
    """The sensor whose readings change detection watches: F components per reading.

    Attributes:
        key: the `info` key a step's reading is under ("sensor", or "distance" for a scalar).
        readings: states -> (k, F) noise-free readings in the env's current world.
        noise: standard deviation of the readings' Gaussian noise (0: exact).
        range: the readings' cap (None: uncapped).
    """

    def __init__(self, key: str, readings: Callable[[np.ndarray], np.ndarray], noise: float,
                 range_: float | None) -> None:
        self.key, self._readings, self.noise, self.range = key, readings, float(noise), range_

    def readings(self, states: np.ndarray) -> np.ndarray:
        out = np.asarray(self._readings(np.asarray(states, dtype=np.int64)), dtype=np.float64)
        return out[:, None] if out.ndim == 1 else out


class EnvContract:
    """What seapot knows about one env; see the module docstring for where each piece comes from.

    Args:
        env: a Gymnasium env (any wrappers), or None (an agent built without one: defaults).

    Raises:
        ConfigError: the action space is not `Discrete`.
    """

    def __init__(self, env: Any) -> None:
        from seapot.envs import toytext

        self.env = env
        self.name = _env_name(env) if env is not None else "no env"
        self._profile = toytext.profile(env) if env is not None else {}
        if env is not None and not isinstance(env.action_space, spaces.Discrete):
            raise ConfigError(f"seapot needs a Discrete action space; {self.name} has {env.action_space}")
        self.n_actions = int(env.action_space.n) if env is not None else 0

    def _get(self, name: str, default: Any = None) -> Any:
        if self.env is None:
            return default
        value = find(self.env, name, _MISSING)
        if value is _MISSING:
            value = self._profile.get(name, default)
        return value

    # -- state index ---------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """The state count: `n_states`, else a Discrete observation space's n.

        Raises:
            ConfigError: neither is there.
        """
        n = self._get("n_states")
        if n is not None:
            return int(n)
        if self.env is not None and isinstance(self.env.observation_space, spaces.Discrete):
            return int(self.env.observation_space.n)
        raise ConfigError(
            f"cannot find a discrete state in {self.name}: it needs either `n_states` with "
            "info['state'], or a Discrete observation space (wrap a MiniGrid env in "
            "seapot.envs.minigrid.MiniGridAdapter; see docs/envs.md)")

    def adapter(self, info: dict[str, Any] | None = None):
        """The `seapot.adapter.StateAdapter` that reads state and sensor from (obs, info)."""
        from seapot.adapter import DiscreteObsAdapter, InfoStateAdapter, VectorSensorAdapter

        n_states = self._get("n_states")
        vector = self._has_vector_sensor()
        if n_states is not None and (info is None or "state" in info):
            if vector:
                return VectorSensorAdapter(int(n_states), self.n_actions, from_info=True)
            return InfoStateAdapter(int(n_states), self.n_actions)
        if not isinstance(self.env.observation_space, spaces.Discrete):
            if n_states is not None:
                raise ConfigError(f"{self.name} has n_states but its info has no 'state' key: report the "
                                  "state index as info['state'] on reset and every step (docs/envs.md)")
            self.n_states  # noqa: B018 -- raises the ConfigError that names what is missing
        n = int(self.env.observation_space.n)
        if vector:
            return VectorSensorAdapter(n, self.n_actions, from_info=False)
        return DiscreteObsAdapter(n, self.n_actions)

    # -- sensor -------------------------------------------------------------------------------
    def _has_vector_sensor(self) -> bool:
        return callable(self._get("sensor_readings"))

    @property
    def sensor(self) -> Sensor | None:
        """The env's sensor, or None where it has none (toy-text)."""
        noise, cap = float(self._get("sensor_noise", 0.0) or 0.0), self._get("sensor_range")
        cap = None if cap is None else float(cap)
        if self._has_vector_sensor():
            return Sensor("sensor", self._get("sensor_readings"), noise, cap)
        true = self._get("true_distance")
        if callable(true):
            return Sensor("distance", true, noise, cap)
        return None

    # -- actions, task ------------------------------------------------------------------------
    @property
    def navigation_actions(self) -> np.ndarray | None:
        """A' of a sub-space: the env's `navigation_actions`, or None (every action)."""
        nav = self._get("navigation_actions")
        return None if nav is None else np.asarray([int(a) for a in nav], dtype=np.int64)

    @property
    def task_actions(self) -> np.ndarray:
        """int64 indices of the actions the task can use (all, if the env does not say)."""
        actions = self._get("task_actions")
        if actions is None:
            return np.arange(self.n_actions, dtype=np.int64)
        return np.asarray([int(a) for a in actions], dtype=np.int64)

    @property
    def successor_if_open(self) -> Callable[[np.ndarray, int], np.ndarray] | None:
        """The env's `successor_if_open(states, action)`: where a move the source saw stay put
        would lead if what stops it were gone (-1: nowhere). Without it the default cannot
        hope a wall is open (`seapot.widening`), and does without."""
        return self._get("successor_if_open")

    @property
    def task_slices(self) -> int:
        """How many task slices share one pose (state = pose * k + slice); 1 if not said."""
        return int(self._get("task_slices", 1) or 1)

    @property
    def step_reward(self) -> float:
        """The reward per step, 0 if the env does not declare one."""
        return float(self._get("step_reward", 0.0) or 0.0)

    @property
    def max_steps(self) -> int | None:
        """The episode step limit: `max_steps`, else the spec's `max_episode_steps`, else None."""
        steps = self._get("max_steps")
        if not steps and self.env is not None:
            steps = getattr(_spec(self.env), "max_episode_steps", None)
        return int(steps) if steps else None

    # -- source knowledge ---------------------------------------------------------------------
    @property
    def source_kind(self) -> str:
        """Where source knowledge can come from: "model", "simulator" or "learn"."""
        if callable(self._get("transition_table")) or self._get("P") is not None:
            return "model"
        if callable(self._get("restore")):
            return "simulator"
        return "learn"

    def model(self):
        """The env's true model as a `TabularMDP` (current world).

        Raises:
            ConfigError: the env has no state index, or no model and no simulator.
        """
        from seapot.mdp import TabularMDP

        self.n_states  # noqa: B018 -- a model needs a state index: say first if there is none
        table = self._get("transition_table")
        if callable(table):
            return TabularMDP.from_transition_table(table())
        P = self._get("P")
        if P is not None:
            return TabularMDP.from_gymnasium_P(P, self.n_states, self.n_actions)
        if callable(self._get("restore")):
            from seapot.envs.simulate import model_by_stepping

            return model_by_stepping(self)
        raise ConfigError(
            f"{self.name} has no source model: give it `transition_table()`, a toy-text `P` or a "
            "simulator `restore(state)` (docs/envs.md), or learn the source with "
            "`seapot learn-source`")

    def standable(self) -> np.ndarray:
        """bool (S,): states an agent can stand and act in; the rest is new ground."""
        fn = self._get("standable_states")
        if callable(fn):
            mask = np.asarray(fn(), dtype=bool)
            if mask.shape != (self.n_states,):
                raise ConfigError(f"{self.name}: standable_states() gave shape {mask.shape}, "
                                  f"expected ({self.n_states},)")
            return mask
        return np.ones(self.n_states, bool)

    # -- outcome ------------------------------------------------------------------------------
    def goal_mask(self) -> np.ndarray | None:
        """bool (S,) of the states where ending counts as success, if the env says."""
        goals = self._get("goal_states")
        if goals is None:
            return None
        goals = goals() if callable(goals) else goals
        goals = np.asarray(goals)
        if goals.dtype == bool:
            return goals
        mask = np.zeros(self.n_states, bool)
        mask[goals.astype(np.int64)] = True
        return mask

    def failure_step(self) -> Callable[[float, dict[str, Any]], bool] | None:
        """A rule (reward, info) -> bool for a step that fails the episode without ending it
        (CliffWalking's cliff sends the agent back to the start), or None."""
        return self._get("failure_step")

    def outcome(self) -> Callable[[bool, dict[str, Any], int], bool]:
        """success(terminated, info, last state): the env's verdict on an episode that ended."""
        goals = self.goal_mask()

        def success(terminated: bool, info: dict[str, Any], state: int) -> bool:
            if "success" in info or info.get("hazard"):
                return bool(info.get("success", False))
            if not terminated:
                return False
            return bool(goals[int(state)]) if goals is not None else True

        return success

    # -- geometry (the manhattan potential) ---------------------------------------------------
    def geometry(self) -> tuple[Callable, Callable] | None:
        """(state_cells, goal_cell) where the env has both, else None."""
        cells, goal = self._get("state_cells"), self._get("goal_cell")
        return (cells, goal) if callable(cells) and callable(goal) else None


def contract(env: Any) -> EnvContract:
    """The contract of `env` (None: an env-less agent's defaults)."""
    return env if isinstance(env, EnvContract) else EnvContract(env)


def make_adapter(env: Any, info: dict[str, Any] | None = None):
    """The `seapot.adapter.StateAdapter` for `env`, as its contract says.

    Args:
        env: a Gymnasium env with a `Discrete` action space (any wrappers).
        info: an info dict from `env.reset()`, if at hand; it confirms that `info["state"]`
            exists before the state-index adapter is chosen.

    Raises:
        ConfigError: the env has neither a state index nor a `Discrete` observation space, or
            its action space is not `Discrete`.
    """
    return contract(env).adapter(info)


def n_states(env: Any) -> int:
    """The env's state count (see `EnvContract.n_states`)."""
    return contract(env).n_states
