"""The adapter between a Gymnasium environment and seapot's tabular agents.

seapot plans over state indices 0..n_states-1 and watches sensor readings for change; a
Gymnasium env speaks in observations. An adapter says how to read one from the other, so the
agents stay ignorant of what the observations look like:

- `state(obs, info)`: the discrete state index,
- `features(obs, info)`: the sensor readings whose history change detection watches (the
  distance sensor for voxelhome; none for FrozenLake or Taxi).

`seapot.envs.contract.make_adapter(env)` picks one as the env's contract says (documented in
docs/envs.md): envs that report a state index (`n_states` and `info["state"]`, voxelhome)
use that; envs with a `Discrete` observation space use the observation itself; a vector sensor
(`sensor_readings` with `info["sensor"]`) is read whole.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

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


class VectorSensorAdapter:
    """For envs whose sensor is a vector under `info["sensor"]` (MiniGrid's view, rays).

    Args:
        n_states: the state count.
        n_actions: the action count.
        from_info: the state index is `info["state"]` (else the observation itself).
    """

    def __init__(self, n_states: int, n_actions: int, from_info: bool = True) -> None:
        self.n_states = n_states
        self.n_actions = n_actions
        self.from_info = from_info

    def state(self, obs: Any, info: dict[str, Any]) -> int:
        if not self.from_info:
            return int(obs)
        try:
            return int(info["state"])
        except KeyError:
            raise ConfigError("the env's info has no 'state' key; give the state index there "
                              "(docs/envs.md)") from None

    def features(self, obs: Any, info: dict[str, Any]) -> np.ndarray:
        try:
            return np.asarray(info["sensor"], dtype=np.float64).reshape(-1)
        except KeyError:
            raise ConfigError("the env has sensor_readings() but its info has no 'sensor' key; "
                              "report each step's reading there (docs/envs.md)") from None


def n_actions(env: Any) -> int:
    return int(env.action_space.n)
