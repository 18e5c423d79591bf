"""What Gymnasium's toy-text envs leave unsaid, said once so they need no ceremony.

FrozenLake, Taxi and CliffWalking publish their model as `P` and their state as the
observation, which the contract reads as it is. What they do not say:

- FrozenLake: the episode ends in a hole as in the goal; only the goal ('G') is success.
  It pays nothing per step.
- CliffWalking: the cliff does not end the episode (it sends the agent back to the start,
  -100), so a step with that reward fails the episode; the goal (state 47) ends it. -1 a step.
- Taxi: it ends only on a correct drop-off (a success); moving is actions 0-3 (south, north,
  east, west), pick up and drop off are 4 and 5. -1 a step.

The contract falls back on these only where neither the env nor a wrapper says otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CLIFF_REWARD = -100.0


def _cliff_fall(reward: float, info: dict[str, Any]) -> bool:
    """A CliffWalking step into the cliff: it pays -100 and does not end the episode."""
    return reward <= CLIFF_REWARD


def profile(env: Any) -> dict[str, Any]:
    """The defaults a toy-text env needs (empty for any other env)."""
    from gymnasium.envs.toy_text import CliffWalkingEnv, FrozenLakeEnv, TaxiEnv

    base = getattr(env, "unwrapped", env)
    if isinstance(base, FrozenLakeEnv):
        return {"goal_states": np.flatnonzero(np.asarray(base.desc).reshape(-1) == b"G"),
                "step_reward": 0.0}
    if isinstance(base, CliffWalkingEnv):
        goal = int(np.ravel_multi_index((base.shape[0] - 1, base.shape[1] - 1), base.shape))
        return {"goal_states": np.array([goal]), "failure_step": _cliff_fall, "step_reward": -1.0}
    if isinstance(base, TaxiEnv):
        return {"navigation_actions": (0, 1, 2, 3), "step_reward": -1.0}
    return {}
