"""MiniGrid transfer cases: a source layout and a target that differs from it, by name.

Each case is a pair of `MiniGridAdapter`s, the source (where the source task was learned) and
the target (where the agent is put), built by `build_case(name)`; the benchmarks, the tests and
docs/results/minigrid.md use these. All start at the layout's own start pose, so the optimum
from there is exact (`optimum`). FourRooms is generated with seed 0: start (3, 15) facing west,
goal (13, 12), doorways at (9, 7), (6, 9), (14, 9) and (9, 12); the source's route runs through
(9, 12).

- "shut_doorway": the doorway (9, 12) walled up; the way round is through the other three rooms.
- "lava_on_path": lava in that doorway: stepping in ends the episode (-100).
- "wall_opened": the source had (9, 12) walled up and went round; the target has it open.
- "passage_swap": (9, 12) walled up while a new gap opens at (9, 17), where the source had a
  wall, far outside the change's closure: the short way round is one no source knew.
- "distshift": MiniGrid's own DistShift1 -> DistShift2 (the second lava strip moves from row 2
  to row 5, opening a shorter way next to the first).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from seapot.envs.minigrid import MiniGridAdapter, make

DOORWAY, NEW_GAP = (9, 12), (9, 17)
FOUR_ROOMS = "MiniGrid-FourRooms-v0"


def _pair(source_id: str, target_id: str, source_edits=(), target_edits=(),
          **kwargs: Any) -> tuple[MiniGridAdapter, MiniGridAdapter]:
    return (make(source_id, edits=source_edits, **kwargs), make(target_id, edits=target_edits, **kwargs))


CASES: dict[str, Callable[..., tuple[MiniGridAdapter, MiniGridAdapter]]] = {
    "shut_doorway": lambda **kw: _pair(FOUR_ROOMS, FOUR_ROOMS, (), [("wall", [DOORWAY])], **kw),
    "lava_on_path": lambda **kw: _pair(FOUR_ROOMS, FOUR_ROOMS, (), [("lava", [DOORWAY])], **kw),
    "wall_opened": lambda **kw: _pair(FOUR_ROOMS, FOUR_ROOMS, [("wall", [DOORWAY])], (), **kw),
    "passage_swap": lambda **kw: _pair(FOUR_ROOMS, FOUR_ROOMS, (),
                                       [("wall", [DOORWAY]), ("empty", [NEW_GAP])], **kw),
    "distshift": lambda **kw: _pair("MiniGrid-DistShift1-v0", "MiniGrid-DistShift2-v0", **kw),
}


def build_case(name: str, **kwargs: Any) -> tuple[MiniGridAdapter, MiniGridAdapter]:
    """(source env, target env) of case `name`; keyword arguments go to `MiniGridAdapter`
    (sensor, sensor_noise, start).

    Raises:
        ConfigError: an unknown case.
    """
    from seapot.exceptions import ConfigError

    if name not in CASES:
        raise ConfigError(f"unknown MiniGrid case {name!r}; cases: {', '.join(CASES)}")
    return CASES[name](**kwargs)


def optimum(env: MiniGridAdapter, gamma: float = 0.95) -> float:
    """The return of the optimal policy of `env`'s current layout from its start pose (the
    model is deterministic, so one rollout of the exact solution is the expected return)."""
    from seapot.envs.contract import contract
    from seapot.mdp import solve

    mdp = contract(env).model()
    policy = solve(mdp, gamma=gamma).policy
    _, info = env.reset(seed=0)
    s, total = int(info["state"]), 0.0
    for _ in range(int(env.unwrapped.max_steps)):
        k = int(np.argmax(mdp.prob[s, policy[s]]))
        total += float(mdp.reward[s, policy[s], k])
        if mdp.done[s, policy[s], k]:
            break
        s = int(mdp.next_state[s, policy[s], k])
    return total
