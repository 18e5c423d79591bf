"""Potential functions that order a sub-space's local goals (Lemma 3.7: r' = r + Phi(G)).

A potential maps an array of parent states to numbers, higher meaning "a better place to
hand back to the source policy". Three ship here: the target model's value function (what the
agent expects to earn from there, given the changes it has seen; `SourceValuePotential` over
the model's live value array), the source value function (the same, as the source task saw
it) and the negative Manhattan distance to the task's current goal (the paper's example of a
domain heuristic). Any callable of the same shape plugs in;
`make_potential` finds them by name.

The contract (tests/test_plugin_contracts.py checks it): called with an int array of parent
states (possibly empty), it returns a float array of the same shape, finite everywhere, each
entry depending on its state alone (not on the rest of the batch), so that it orders the
frontier: `extract_subspace` sorts local goals by it, highest first.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from seapot.exceptions import ConfigError

Potential = Callable[[np.ndarray], np.ndarray]


class SourceValuePotential:
    """Phi(g) = V_source(g)."""

    name = "source_value"

    def __init__(self, value: np.ndarray) -> None:
        self.value = np.asarray(value, dtype=np.float64)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        return self.value[np.asarray(states, dtype=np.int64)]


class ManhattanPotential:
    """Phi(g) = -(|x - x_goal| + |y - y_goal|): closer to the task's current target is better.

    Needs an environment that can say where states are (`state_cells`) and where the task
    wants the agent next (`goal_cell`), as voxelhome's does.
    """

    name = "manhattan"

    def __init__(self, env) -> None:
        from seapot.envs.contract import contract

        geometry = contract(env).geometry()
        if geometry is None:
            raise ConfigError(
                "the manhattan potential needs an environment with state_cells() and goal_cell() "
                "(voxelhome has them); use potential='source_value' for this environment"
            )
        self.state_cells, self.goal_cell = geometry

    def __call__(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64)
        if states.size == 0:
            return np.zeros(0)
        cells = self.state_cells(states)
        goals = np.array([self.goal_cell(int(s)) for s in states])
        return -np.abs(cells - goals).sum(axis=1).astype(np.float64)


POTENTIALS = ("target_value", "source_value", "manhattan")


def make_potential(name: str, *, value: np.ndarray | None = None, env=None) -> Potential:
    """A potential by name ("target_value", "source_value" or "manhattan").

    "target_value" is the target model's value function, passed as `value`: the array is read
    live, so goals are ordered by what the agent knows now (any potential is allowed by
    Lemma 3.7; section 8 plans to exploit the learned models this way).

    Raises:
        ConfigError: for an unknown name, or when what the potential needs is missing.
    """
    if name in ("source_value", "target_value"):
        if value is None:
            raise ConfigError(f"the {name} potential needs a value function")
        return SourceValuePotential(value)
    if name == "manhattan":
        if env is None:
            raise ConfigError("the manhattan potential needs the environment")
        return ManhattanPotential(env)
    raise ConfigError(f"unknown potential {name!r}; potentials: {', '.join(POTENTIALS)}")
