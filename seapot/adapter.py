"""The adapter between a Gymnasium environment and seapot's tabular agents.

seapot plans over state indices 0..n_states-1 and watches sensor readings for change; a
Gymnasium env speaks in observations. An adapter says how to read one from the other, so the
agents stay ignorant of what the observations look like:

- `state(obs, info)`: the discrete state index,
- `features(obs, info)`: the sensor readings whose history change detection watches (the
  distance sensor for voxelhome; none for FrozenLake or Taxi).

`make_adapter(env)` picks one: envs that report a factored state index (voxelhome sets
`env.unwrapped.n_states` and `info["state"]`) use that; envs with a `Discrete` observation
space use the observation itself.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from gymnasium import spaces

from seapot.exceptions import ConfigError

_NO_FEATURES = np.zeros(0)


class StateAdapter(Protocol):
    """What seapot needs to know about an environment."""

    n_states: int
    n_actions: int

    def state(self, obs: Any, info: dict[str, Any]) -> int: ...

    def features(self, obs: Any, info: dict[str, Any]) -> np.ndarray: ...


class DiscreteObsAdapter:
    """For envs whose observation is the state index (FrozenLake, Taxi, CliffWalking)."""

    def __init__(self, n_states: int, n_actions: int) -> None:
        self.n_states = n_states
        self.n_actions = n_actions

    def state(self, obs: Any, info: dict[str, Any]) -> int:
        return int(obs)

    def features(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        return _NO_FEATURES


class InfoStateAdapter:
    """For envs that report the state index as `info["state"]` (voxelhome).

    Args:
        n_states: the state count (`env.unwrapped.n_states`).
        n_actions: the action count.
        feature_keys: `info` keys of sensor readings, in order; missing keys are skipped.
    """

    def __init__(self, n_states: int, n_actions: int,
                 feature_keys: tuple[str, ...] = ("distance",)) -> None:
        self.n_states = n_states
        self.n_actions = n_actions
        self.feature_keys = feature_keys

    def state(self, obs: Any, info: dict[str, Any]) -> int:
        try:
            return int(info["state"])
        except KeyError:
            raise ConfigError("the env's info has no 'state' key; InfoStateAdapter needs the "
                              "state index there (as voxelhome reports it)") from None

    def features(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        return np.array([float(info[k]) for k in self.feature_keys if k in info])


def make_adapter(env: Any, info: dict[str, Any] | None = None) -> StateAdapter:
    """The adapter for `env`.

    Args:
        env: a Gymnasium env with a `Discrete` action space.
        info: an info dict from `env.reset()`, if at hand; it confirms that `info["state"]`
            exists before the state-index adapter is chosen.

    Raises:
        ConfigError: the env has neither a state index nor a `Discrete` observation space, or
            its action space is not `Discrete`.
    """
    if not isinstance(env.action_space, spaces.Discrete):
        raise ConfigError(f"seapot needs a Discrete action space; {env.spec.id if env.spec else env} "
                          f"has {env.action_space}")
    n_actions = int(env.action_space.n)
    n_states = getattr(env.unwrapped, "n_states", None)
    if n_states is not None and (info is None or "state" in info):
        return InfoStateAdapter(int(n_states), n_actions)
    if isinstance(env.observation_space, spaces.Discrete):
        return DiscreteObsAdapter(int(env.observation_space.n), n_actions)
    raise ConfigError(
        f"cannot find a discrete state in {env.spec.id if env.spec else env}: it needs either "
        "`env.unwrapped.n_states` with info['state'], or a Discrete observation space"
    )


def n_states(env: Any) -> int:
    """The env's state count: `env.unwrapped.n_states` (voxelhome), else a Discrete observation space's n."""
    base = env.unwrapped
    if hasattr(base, "n_states"):
        return int(base.n_states)
    return int(env.observation_space.n)


def n_actions(env: Any) -> int:
    return int(env.action_space.n)
