"""What every baseline takes from the env in the same way: the task's actions and Q0.

Fair comparison needs each method to start from the same facts about the task:

- `task_actions(env)`: the actions the task can use. voxelhome envs say so themselves
  (`task_actions`: forward and the turns for navigation, where a pick up or put down is
  always invalid; all five for pick-and-place), as SEAPoT already restricts its sub-spaces to
  them; a plain Gymnasium env gets all its actions.
- `initial_value(env, gamma)`: the rule every Q-learning baseline (PPR, reward shaping,
  Dyna-Q) starts its table with, Q0 = r_step / (1 - gamma): the value of an episode that pays
  the step reward forever, -20 at gamma 0.95. It is the lowest value a valid action can have
  under step costs alone, so an untried action is no better than one known to lead nowhere
  (Q0 = 0 is optimistic under -1 a step: every untried pair looks worth trying, an invalid
  -10 action included, in every state), while an action that leads towards the goal rises
  above it and one that costs more (-10, -100) falls below it after a single try. r_step is
  the env's `step_reward` (voxelhome: -1; see `seapot.envs.contract`), else 0, Watkins' zero start, which is the same
  rule for tasks that pay nothing until the goal (FrozenLake).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from seapot.envs.contract import contract


def task_actions(env: Any) -> np.ndarray:
    """int64 indices of the actions the env's task can use (all, if the env does not say)."""
    return contract(env).task_actions


def action_mask(env: Any) -> np.ndarray:
    """bool (A,): True for the task's actions."""
    mask = np.zeros(int(env.action_space.n), bool)
    mask[task_actions(env)] = True
    return mask


def step_reward(env: Any) -> float:
    """The env's reward per step (`step_reward`), 0 if it does not declare one."""
    return contract(env).step_reward


def initial_value(env: Any, gamma: float) -> float:
    """Q0 = r_step / (1 - gamma), the value of never finishing (see the module docstring)."""
    return step_reward(env) / (1.0 - gamma)
