"""`VoxelHomeEnv`: the voxel house as a Gymnasium environment (Malmo-like discrete movement).

## Description
An agent with a position, a heading, an inventory and a viewpoint moves through a voxel house
and either navigates to a landmark or carries an item from one landmark to another. The house
can be edited at any time (`env.unwrapped.world`), also mid-episode; the next step meets the new
dynamics.

## Action Space
`Discrete(5)`: 0 forward, 1 turn left, 2 turn right, 3 pick up, 4 put down. With probability
`slip` (default 0.2, the paper's 80/20) the agent turns left or right instead (half each).
`task_actions` is the part of them the task can use: the first three for navigation, all five
for pick-and-place.

## Observation Space
`Dict`: `cell` (x, y), `heading` (0 north, 1 east, 2 south, 3 west), `inventory` (one bit per
pickable item type), `viewpoint` (a `view_size` x `view_size` egocentric grid of block ids at
body height, row 0 the agent's own row, then rows ahead; columns left to right), `distance`
(the distance sensor delta: k free cells ahead read k + 0.5, capped at `sensor_range`, with
Gaussian noise `sensor_noise`), `task` (p, d). `info["state"]` is the factored state index.

## Rewards
-1 per step, +20 on completing the task, -10 for an invalid pick up or put down;
`hazard_reward` (default -100, as Malmo's cliff-walking mission) for stepping onto a hazard.
A Malmo mission's own task (`malmo=` without a task, or goal "mission") uses the mission's
rewards instead: its RewardForSendingCommand a step, and at each of its ends (`Navigate.ends`)
the whole reward Malmo gives for the step that ends it there.

## Termination
Navigation ends on entering the goal cell; pick-and-place on a valid put down at the
destination. Stepping onto a hazard (lava underfoot or at feet level) ends the episode too,
without success (`info["hazard"]`). A task's ends end it on entering their cells
(`info["end"]`, and `info["success"]` at the mission's best end, else `info["hazard"]`).
Episodes are truncated after `max_steps`.

## Registered Configurations
See `voxelhome.register_envs`: `voxelhome/Taxi-v0`, `Household-v0`, `Minecraft-v0` (pick-and-place,
2,000 / 8,000 / 63,360 states), their `...Nav-v0` navigation versions, and `voxelhome/House-v0`,
which takes `house=` (a built-in name, a `House`, a `World`) or `malmo=` (a mission XML path).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from voxelhome.blocks import BLOCKS, ITEM_IDS, WALL, BY_NAME
from voxelhome.errors import TaskError
from voxelhome.house import House
from voxelhome.houses import get_house
from voxelhome.tasks import (
    INVALID_REWARD, MISSION_GOAL, STEP_REWARD, SUCCESS_REWARD, Task, make_task, state_count, task_shape,
)
from voxelhome.world import HEADING_DX, HEADING_DY, Heading, World


class Actions(IntEnum):
    FORWARD = 0  # move one cell ahead, if nothing blocks it
    TURN_LEFT = 1  # rotate 90 degrees counter-clockwise
    TURN_RIGHT = 2  # rotate 90 degrees clockwise
    PICK_UP = 3  # take the item lying on the agent's cell
    PUT_DOWN = 4  # put the carried item down on the agent's cell


# Plain ints for the step loop (comparing with the enum's members costs an attribute lookup each).
_FORWARD, _TURN_LEFT, _TURN_RIGHT, _PICK_UP = (int(a) for a in (Actions.FORWARD, Actions.TURN_LEFT,
                                                                   Actions.TURN_RIGHT, Actions.PICK_UP))
_RANDOM_BLOCK = 4096  # random numbers are drawn in blocks: one numpy call per 4096 steps


@dataclass(frozen=True)
class TransitionTable:
    """The true model of the current world: K successors per (state, action), padded with p=0."""

    next_state: np.ndarray  # int64 (S, A, K)
    prob: np.ndarray  # float64 (S, A, K)
    reward: np.ndarray  # float64 (S, A, K)
    done: np.ndarray  # bool (S, A, K): the transition ends the episode


class VoxelHomeEnv(gym.Env):
    """A voxel house task; see the module docstring for spaces, rewards and termination.

    Args:
        house: a built-in house name, a `House`, or a `World` (used as is, edits included).
        task: "pick_and_place", "navigate", a task object, or a dict of its fields; None (the
            default) is pick-and-place, or with `malmo` the mission's own task, as is a navigate
            task with goal "mission" (`Mission.task()`: its goal, ends and rewards).
        slip: probability that an action turns the agent left or right instead.
        sensor_noise: standard deviation of the distance sensor's Gaussian noise.
        sensor_range: the distance sensor's cap (default: the longer side of the house + 0.5).
        max_steps: truncation horizon (default: 10 x the number of cells).
        start: a fixed start pose (x, y, heading), or None for a random free cell and heading.
        view_size: side of the egocentric viewpoint grid (odd).
        malmo: a Malmo mission XML file to read the house (and start pose) from; a pick-and-place
            task's item in its start inventory is held at the start of every episode.
        hazard_reward: the reward for stepping onto a hazard, which ends the episode.
        render_mode: "rgb_array", "ansi" or None.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}
    navigation_actions = (Actions.FORWARD, Actions.TURN_LEFT, Actions.TURN_RIGHT)  # what moving needs
    step_reward = STEP_REWARD  # the reward scale learners set their initial values by

    def __init__(
        self,
        house: str | House | World = "household",
        task: str | Task | dict | None = None,
        slip: float = 0.2,
        sensor_noise: float = 0.1,
        sensor_range: float | None = None,
        max_steps: int | None = None,
        start: tuple[int, int, int] | None = None,
        view_size: int = 3,
        malmo: str | None = None,
        hazard_reward: float = -100.0,
        render_mode: str | None = None,
    ) -> None:
        mission = None
        if malmo is not None:
            from voxelhome.malmo import load_mission

            mission = load_mission(malmo)
            world, start = mission.world, (start or mission.start)
        elif isinstance(house, World):
            world = house
        else:
            world = (get_house(house) if isinstance(house, str) else house).build()
        if not 0.0 <= slip <= 1.0:
            raise TaskError(f"slip must be in [0, 1], got {slip}")
        if sensor_noise < 0:
            raise TaskError(f"sensor_noise must be >= 0, got {sensor_noise}")
        if view_size < 1 or view_size % 2 == 0:
            raise TaskError(f"view_size must be a positive odd number, got {view_size}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise TaskError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.world = world
        if task is None:
            task = mission.task() if mission is not None else "pick_and_place"
        self.task = make_task(task)
        if mission is not None and getattr(self.task, "goal", None) == MISSION_GOAL:
            self.task = make_task(mission.task())
        self.slip = float(slip)
        self.hazard_reward = float(hazard_reward)
        self.sensor_noise = float(sensor_noise)
        self.sensor_range = float(sensor_range if sensor_range is not None else max(world.width, world.depth) + 0.5)
        self.max_steps = int(max_steps if max_steps is not None else 10 * world.n_cells)
        self.start = start
        self.view_size = view_size
        self.render_mode = render_mode

        names = list(world.landmarks)
        places, goals = self.task.resolve(names)
        self.places, self.goals = places, goals
        self.n_p, self.n_d = task_shape(places, goals)  # p == len(places): the item is held
        self.held = len(places)
        self.n_cells = world.n_cells
        self.n_states = state_count(self.n_cells, places, goals)
        # State index = pose * task_slices + (p, d): moving and turning keep the slice, so
        # agents may share what they learn of the house's dynamics across task slices.
        self.task_slices = self.n_p * self.n_d
        self._place_cells = [self._cell_index(*world.landmarks[n]) for n in places]
        self._goal_cells = [self._cell_index(*world.landmarks[n]) for n in goals]
        item = getattr(self.task, "item", None)
        self.item_id = BY_NAME[item].id if item else None
        self._start_held = bool(places) and mission is not None and item in mission.held
        self.step_reward = float(getattr(self.task, "step_reward", STEP_REWARD))
        # Cells that end the episode with their own reward (a Malmo mission's ends): cell -> end.
        self._end_at: dict[int, tuple[float, bool, str]] = {}
        for end in getattr(self.task, "ends", ()):
            for x, y in end.cells:
                if not world.inside(x, y):
                    raise TaskError(f"end {end.name!r}: cell ({x}, {y}) is outside {world.name!r}")
                self._end_at.setdefault(self._cell_index(x, y), (float(end.reward), bool(end.success), end.name))
        self._end_mask = np.zeros(self.n_cells, bool)
        self._end_reward = np.zeros(self.n_cells)
        for c, (r, _, _) in self._end_at.items():
            self._end_mask[c], self._end_reward[c] = True, r

        self.action_space = spaces.Discrete(len(Actions))
        self.observation_space = spaces.Dict(
            {
                "cell": spaces.MultiDiscrete([world.width, world.depth]),
                "heading": spaces.Discrete(4),
                "inventory": spaces.MultiBinary(len(ITEM_IDS)),
                "viewpoint": spaces.Box(0, len(BLOCKS) - 1, (view_size, view_size), np.uint8),
                "distance": spaces.Box(0.0, self.sensor_range, (1,), np.float32),
                "task": spaces.MultiDiscrete([self.n_p, self.n_d]),
            }
        )
        # Read-only observation pieces shared between steps (they never change in place).
        cells = np.arange(self.n_cells, dtype=np.int64)  # (x, y) of cell = y * W + x; rows are read-only views
        self._cell_obs = list(_frozen(np.stack([cells % world.width, cells // world.width], axis=1)))
        self._task_obs = [[_frozen(np.array([p, d], dtype=np.int64)) for d in range(self.n_d)] for p in range(self.n_p)]
        self._inventory_obs = [_frozen(np.zeros(len(ITEM_IDS), np.int8)), _frozen(self._held_vector())]
        self._layout_rev = -1
        self._view_rev = -1
        self._views: dict[tuple[int, int, int], np.ndarray] = {}
        self._table: tuple[int, TransitionTable] | None = None
        self._outcome_cache: tuple[int, tuple] | None = None
        self._uniform = np.empty(0)
        self._normal = np.empty(0)
        self._ui = self._ni = 0
        self.cell = self.heading = self.p = self.d = 0
        self.steps = 0

    # -- state index -------------------------------------------------------------------------
    def _cell_index(self, x: int, y: int) -> int:
        return self.world.cell(x, y)

    def encode(self, cell: int, heading: int, p: int, d: int) -> int:
        """The factored state index: ((cell * 4 + heading) * |p| + p) * |d| + d, cell = y * W + x."""
        return ((cell * 4 + heading) * self.n_p + p) * self.n_d + d

    def decode(self, state: int | np.ndarray) -> tuple[Any, Any, Any, Any]:
        """(cell, heading, p, d) of a state index (or an array of them)."""
        rest, d = np.divmod(state, self.n_d)
        rest, p = np.divmod(rest, self.n_p)
        cell, heading = np.divmod(rest, 4)
        return cell, heading, p, d

    @property
    def task_actions(self) -> tuple[Actions, ...]:
        """The actions the task can use: moving for navigation (a pick up or put down there is
        always invalid), all five for pick-and-place. Every method gets the same set."""
        return tuple(Actions) if self.places else self.navigation_actions

    @property
    def state(self) -> int:
        return self.encode(self.cell, self.heading, self.p, self.d)

    def pose(self, state: int) -> tuple[int, int, Heading]:
        """(x, y, heading) of a state index."""
        cell, heading, _, _ = self.decode(int(state))
        return (*self.world.xy(int(cell)), Heading(int(heading)))

    def state_cells(self, states: np.ndarray) -> np.ndarray:
        """(k, 2) array of the (x, y) cells of `states`, for potentials and drawing."""
        cell = np.asarray(states) // (4 * self.n_p * self.n_d)
        return np.stack([cell % self.world.width, cell // self.world.width], axis=-1)

    def standable_states(self) -> np.ndarray:
        """bool (S,): states whose cell is not blocked; an index over the whole grid also holds
        wall cells, which the agent never stands in (seapot's env contract: new ground)."""
        cells = self.state_cells(np.arange(self.n_states))
        return ~self.world.blocked[cells[:, 0], cells[:, 1]]

    def goal_cell(self, state: int) -> tuple[int, int]:
        """Where the task wants the agent next from `state`: the item, or the destination."""
        _, _, p, d = self.decode(int(state))
        cell = self._goal_cells[d] if (not self.places or p == self.held) else self._place_cells[p]
        return self.world.xy(cell)

    def move_item(self, place: str, *, now: bool = True) -> bool:
        """Someone moves the task's item to landmark `place` (a change of task, not of house).

        Later episodes start with the item there. With `now`, and unless the agent carries it,
        it lies there from this step on, and the state index changes; returns whether it did.

        Raises:
            TaskError: the task has no item, or `place` is not one of its places.
        """
        if not self.places:
            raise TaskError(f"move_item: the {type(self.task).__name__} task has no item to move")
        if place not in self.places:
            raise TaskError(f"move_item: {place!r} is not a place of this task; places: {', '.join(self.places)}")
        self.task = dataclasses.replace(self.task, source=place)
        if not now or self.p == self.held or self.p == self.places.index(place):
            return False
        self.p = self.places.index(place)
        return True

    # -- gymnasium -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._ui = self._ni = len(self._uniform)  # refill from the new generator
        self._sync_layout()
        rng = self.np_random
        if self.places:
            src = self._pick_name(self.task.source, self.places, rng)
            dst_choices = [n for n in self.places if n != self.places[src]]
            dst = self.places.index(self.task.destination) if self.task.destination else self.places.index(
                dst_choices[int(rng.integers(len(dst_choices)))]
            )
            self.p, self.d = (self.held if self._start_held else src), dst
        else:
            self.p = 0
            self.d = self._pick_name(getattr(self.task, "goal", None), self.goals, rng)
        self.cell, self.heading = self._start_pose(rng)
        self.steps = 0
        self.world.agent_cell = self.world.xy(self.cell)
        distance = self._read_distance()
        return self._obs(distance), {"state": self.state, "distance": distance}

    def step(self, action):
        a = int(action)
        if not 0 <= a < len(Actions):
            raise ValueError(f"invalid action {action!r}; actions are 0..4 ({', '.join(x.name for x in Actions)})")
        if self.world.layout_revision != self._layout_rev:
            self._sync_layout()
        if self.slip > 0.0:
            u = self._next_uniform()
            if u < self.slip:
                a = _TURN_LEFT if u < 0.5 * self.slip else _TURN_RIGHT
        reward, terminated, hazard, end = self.step_reward, False, False, None
        if a == _FORWARD:
            self.cell = self._fwd[self.cell * 4 + self.heading]
            self.world.agent_cell = self.world.xy(self.cell)
            end = self._end_at.get(self.cell) if self._end_at else None
            if end is not None:  # a mission's end: its own reward; success only at its best end
                reward, terminated, hazard = end[0], True, not end[1]
            elif self._hazard[self.cell]:
                reward, terminated, hazard = self.hazard_reward, True, True
            elif not self.places and self.cell == self._goal_cells[self.d]:
                reward, terminated = SUCCESS_REWARD, True
        elif a == _TURN_LEFT:
            self.heading = (self.heading - 1) % 4
        elif a == _TURN_RIGHT:
            self.heading = (self.heading + 1) % 4
        elif a == _PICK_UP:
            if self.places and self.p != self.held and self.cell == self._place_cells[self.p]:
                self.p = self.held
            else:
                reward = INVALID_REWARD
        else:  # PUT_DOWN
            if self.places and self.p == self.held and self.cell == self._goal_cells[self.d]:
                reward, terminated = SUCCESS_REWARD, True
            else:
                reward = INVALID_REWARD
        self.steps += 1
        truncated = not terminated and self.steps >= self.max_steps
        distance = self._read_distance()
        info = {"state": self.state, "distance": distance}
        if end is not None:
            info["end"] = end[2]
        if hazard:
            info["hazard"] = True
        elif terminated:
            info["success"] = True
        return self._obs(distance), reward, terminated, truncated, info

    def render(self):
        from voxelhome import render

        if self.render_mode == "rgb_array":
            return render.top_down(self)
        if self.render_mode == "ansi":
            return render.ansi(self)
        return None

    # -- model of the current world (for checking and drawing; learners must not peek) -----------
    def transition_table(self) -> TransitionTable:
        """The exact dynamics of the current world, vectorised over all states."""
        self._sync_layout()
        if self._table is not None and self._table[0] == self.world.layout_revision:
            return self._table[1]
        table = self._build_table()
        self._table = (self.world.layout_revision, table)
        return table

    def true_distance(self, states: np.ndarray) -> np.ndarray:
        """The noise-free distance sensor reading in each of `states` (current world)."""
        self._sync_layout()
        cell, heading, _, _ = self.decode(np.asarray(states, dtype=np.int64))
        return np.asarray(self._dist)[cell * 4 + heading]

    def successor_if_open(self, states: np.ndarray, action: int) -> np.ndarray:
        """Where `action` would lead from each of `states` if the cell ahead were free: for
        forward, the cell ahead with the same heading and task (-1 outside the house); -1 for
        every other action. Part of the env contract (docs/envs.md): it lets an agent hope
        that a wall or furniture the source ran into is gone, and plan to try it."""
        states = np.asarray(states, dtype=np.int64)
        out = np.full(states.shape, -1, np.int64)
        if action != int(Actions.FORWARD):
            return out
        W, H = self.world.width, self.world.depth
        cell, h, p, d = self.decode(states)
        x, y = cell % W + np.asarray(HEADING_DX)[h], cell // W + np.asarray(HEADING_DY)[h]
        inside = (x >= 0) & (x < W) & (y >= 0) & (y < H)
        ahead = self.encode(np.where(inside, y * W + x, 0), h, p, d)
        return np.where(inside, ahead, -1)

    def successors(self, state: int) -> list[np.ndarray]:
        """For each action, the distinct states reachable from `state` in the current world."""
        t = self.transition_table()
        return [np.unique(t.next_state[state, a][t.prob[state, a] > 0]) for a in range(len(Actions))]

    def step_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What `step` does without its slip, as arrays over all states (current world):
        next_state[s, a] and reward[s, a] of action a carried out in state s, and ends[s, a],
        whether it ends the episode. For a learner stepped in compiled code (with
        `random_ahead` and `advance`); tests/test_env.py checks them against `step`."""
        self._sync_layout()
        if self._outcome_cache is not None and self._outcome_cache[0] == self.world.layout_revision:
            return self._outcome_cache[1]
        outs = self._outcomes()
        tables = (np.stack([o[0] for o in outs], axis=1).astype(np.int64),
                  np.stack([o[1] for o in outs], axis=1).astype(np.float64),
                  np.stack([o[2] for o in outs], axis=1).astype(np.bool_))
        self._outcome_cache = (self.world.layout_revision, tables)
        return tables

    def random_ahead(self) -> tuple[np.ndarray, np.ndarray]:
        """The slip draws and the sensor-noise draws the coming steps will use, in order (what
        is left of the blocks drawn so far; `step` draws the next block when one runs out)."""
        return (np.asarray(self._uniform[self._ui:], dtype=np.float64),
                np.asarray(self._normal[self._ni:], dtype=np.float64))

    def advance(self, state: int, steps: int, slips_used: int, noise_used: int) -> None:
        """Take `steps` steps that compiled code made with `step_tables` and `random_ahead`
        (none of them ending the episode): the agent is in `state` now, and that many draws of
        each kind are used up, as if `step` had been called `steps` times."""
        cell, heading, p, _ = (int(v) for v in self.decode(int(state)))
        self.cell, self.heading, self.p = cell, heading, p
        self.steps += int(steps)
        self._ui += int(slips_used)
        self._ni += int(noise_used)
        self.world.agent_cell = self.world.xy(self.cell)

    def _outcomes(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per action: (next state, reward, ends the episode) of it carried out in each state."""
        S = self.n_states
        s = np.arange(S)
        cell, h, p, d = self.decode(s)
        fwd = np.asarray(self._fwd, dtype=np.int64).reshape(-1, 4)
        goal_cells = np.asarray(self._goal_cells, dtype=np.int64)
        place_cells = np.asarray(self._place_cells + [-1], dtype=np.int64)  # held: no cell
        hazard = np.asarray(self._hazard, dtype=bool)

        def outcome(act: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            c2, h2, p2 = cell.copy(), h.copy(), p.copy()
            r = np.full(S, self.step_reward)
            done = np.zeros(S, bool)
            if act == Actions.FORWARD:
                c2 = fwd[cell, h]
                if not self.places:
                    done = c2 == goal_cells[d]
                    r[done] = SUCCESS_REWARD
                burnt = hazard[c2]
                done = done | burnt
                r[burnt] = self.hazard_reward
                ends = self._end_mask[c2]
                done = done | ends
                r = np.where(ends, self._end_reward[c2], r)
            elif act == Actions.TURN_LEFT:
                h2 = (h - 1) % 4
            elif act == Actions.TURN_RIGHT:
                h2 = (h + 1) % 4
            elif act == Actions.PICK_UP:
                ok = (p != self.held) & (cell == place_cells[p]) if self.places else np.zeros(S, bool)
                p2 = np.where(ok, self.held, p)
                r[~ok] = INVALID_REWARD
            else:
                ok = (p == self.held) & (cell == goal_cells[d]) if self.places else np.zeros(S, bool)
                done = ok
                r = np.where(ok, SUCCESS_REWARD, INVALID_REWARD)
            return self.encode(c2, h2, p2, d), r, done

        return [outcome(a) for a in range(len(Actions))]

    def _build_table(self) -> TransitionTable:
        S, A, K = self.n_states, len(Actions), 3
        s = np.arange(S)
        cell, h, p, d = self.decode(s)
        goal_cells = np.asarray(self._goal_cells, dtype=np.int64)
        hazard = np.asarray(self._hazard, dtype=bool)
        outs = self._outcomes()
        nxt = np.zeros((S, A, K), np.int64)
        prob = np.zeros((S, A, K))
        rew = np.zeros((S, A, K))
        dn = np.zeros((S, A, K), bool)
        for a in range(A):
            # The intended action, then the two slips (left, right); equal outcomes are merged.
            for k, (act, pr) in enumerate(((a, 1.0 - self.slip), (_TURN_LEFT, self.slip / 2), (_TURN_RIGHT, self.slip / 2))):
                n2, r2, d2 = outs[act]
                merged = np.zeros(S, bool)
                for j in range(k):
                    same = (prob[:, a, j] > 0) & (nxt[:, a, j] == n2) & (dn[:, a, j] == d2) & ~merged
                    prob[same, a, j] += pr
                    merged |= same
                fresh = ~merged & (pr > 0)
                nxt[:, a, k] = np.where(fresh, n2, s)
                prob[:, a, k] = np.where(fresh, pr, 0.0)
                rew[:, a, k] = np.where(fresh, r2, 0.0)
                dn[:, a, k] = fresh & d2
        # Goal cells (navigation) and hazards are terminal: absorbing, worth nothing.
        at_goal = hazard[cell] | self._end_mask[cell] | ((cell == goal_cells[d]) if not self.places else False)
        if at_goal.any():
            nxt[at_goal] = s[at_goal, None, None]
            prob[at_goal] = 0.0
            prob[at_goal, :, 0] = 1.0
            rew[at_goal] = 0.0
            dn[at_goal] = False
            dn[at_goal, :, 0] = True
        return TransitionTable(nxt, prob, rew, dn)

    # -- internals -------------------------------------------------------------------------------
    def _sync_layout(self) -> None:
        """Recompute the per-(cell, heading) forward move and true sensor distance after edits."""
        w = self.world
        if w.layout_revision == self._layout_rev:
            return
        W, H = w.width, w.depth
        free = np.pad(~w.blocked.T, 1, constant_values=False)  # (H+2, W+2); outside blocks
        xs, ys = np.meshgrid(np.arange(W), np.arange(H), indexing="xy")  # (H, W)
        fwd = np.zeros((H, W, 4), np.int64)
        dist = np.zeros((H, W, 4))
        for h in range(4):
            dx, dy = HEADING_DX[h], HEADING_DY[h]
            nx, ny = xs + dx, ys + dy
            ok = free[ny + 1, nx + 1]
            fwd[:, :, h] = np.where(ok, ny * W + nx, ys * W + xs)
            run = np.minimum(_free_run(free[1:-1, 1:-1], dx, dy), int(self.sensor_range))
            dist[:, :, h] = np.minimum(run + 0.5, self.sensor_range)
        self._fwd = fwd.reshape(-1).tolist()  # python lists: scalar indexing is what step() does
        self._dist = dist.reshape(-1).tolist()
        self._hazard = w.hazard.T.reshape(-1).tolist()  # by cell = y * W + x
        self._layout_rev = w.layout_revision

    def _start_pose(self, rng: np.random.Generator) -> tuple[int, int]:
        if self.start is not None:
            x, y, h = (int(v) for v in self.start)
            if self.world.is_blocked(x, y):
                raise TaskError(f"start cell ({x}, {y}) is blocked or outside {self.world.name!r}")
            if self.world.is_hazard(x, y):
                raise TaskError(f"start cell ({x}, {y}) is a hazard (lava) in {self.world.name!r}")
            if not 0 <= h < 4:
                raise TaskError(f"start heading must be 0..3 (north, east, south, west), got {h}")
            return self._cell_index(x, y), h
        free = np.flatnonzero(~(self.world.blocked | self.world.hazard).T.reshape(-1))  # cell = y * W + x
        if not self.places:
            free = free[free != self._goal_cells[self.d]]
        free = free[~self._end_mask[free]]
        if free.size == 0:
            raise TaskError(f"{self.world.name!r} has no free cell to start in")
        return int(free[rng.integers(free.size)]), int(rng.integers(4))

    @staticmethod
    def _pick_name(fixed: str | None, names: list[str], rng: np.random.Generator) -> int:
        return names.index(fixed) if fixed is not None else int(rng.integers(len(names)))

    def _next_uniform(self) -> float:
        if self._ui >= len(self._uniform):
            self._uniform = self.np_random.random(_RANDOM_BLOCK).tolist()
            self._ui = 0
        u = self._uniform[self._ui]
        self._ui += 1
        return u

    def _read_distance(self) -> float:
        true = self._dist[self.cell * 4 + self.heading]
        if self.sensor_noise == 0.0:
            return true
        if self._ni >= len(self._normal):
            self._normal = self.np_random.standard_normal(_RANDOM_BLOCK).tolist()
            self._ni = 0
        z = self._normal[self._ni]
        self._ni += 1
        return min(max(true + self.sensor_noise * z, 0.0), self.sensor_range)

    def _held_vector(self) -> np.ndarray:
        v = np.zeros(len(ITEM_IDS), np.int8)
        if self.item_id is not None:
            v[ITEM_IDS.index(self.item_id)] = 1
        return v

    def item_cell(self) -> tuple[int, int] | None:
        """Where the task's item lies, or None when it is carried (or there is none)."""
        if not self.places or self.p == self.held:
            return None
        return self.world.xy(self._place_cells[self.p])

    def viewpoint(self) -> np.ndarray:
        """The egocentric grid of block ids the agent sees (cached per world revision)."""
        if self._view_rev != self.world.revision:
            self._views.clear()
            self._view_rev = self.world.revision
        item = self.item_cell()
        key = (self.cell, self.heading, -1 if item is None else self.p)
        view = self._views.get(key)
        if view is None:
            view = _frozen(self._compute_view(item))
            self._views[key] = view
        return view

    def _compute_view(self, item: tuple[int, int] | None) -> np.ndarray:
        x0, y0 = self.world.xy(self.cell)
        h = self.heading
        fx, fy = HEADING_DX[h], HEADING_DY[h]
        rx, ry = HEADING_DX[(h + 1) % 4], HEADING_DY[(h + 1) % 4]
        half = self.view_size // 2
        view = np.full((self.view_size, self.view_size), WALL, np.uint8)
        for i in range(self.view_size):
            for j in range(self.view_size):
                x, y = x0 + i * fx + (j - half) * rx, y0 + i * fy + (j - half) * ry
                view[i, j] = self.item_id if (x, y) == item else self.world.body_block(x, y)
        return view

    def _obs(self, distance: float) -> dict[str, Any]:
        # Copies of cached pieces: users keep what they are given (Gymnasium's checker insists).
        return {
            "cell": self._cell_obs[self.cell].copy(),
            "heading": self.heading,
            "inventory": self._inventory_obs[int(bool(self.places) and self.p == self.held)].copy(),
            "viewpoint": self.viewpoint().copy(),
            "distance": np.array([distance], dtype=np.float32),
            "task": self._task_obs[self.p][self.d].copy(),
        }


def _free_run(free: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """(H, W): how many free cells follow each cell in direction (dx, dy) before a blocked one
    or the edge. One running minimum per heading: the cost grows with the cells, not cells x side.
    """
    a = free if dy == 0 else free.T  # rows run along the direction
    if dx + dy < 0:
        a = a[:, ::-1]
    n = a.shape[1]
    blocked_at = np.where(a, n, np.arange(n))  # the index of each blocked cell, n for free ones
    nearest = np.minimum.accumulate(blocked_at[:, ::-1], axis=1)[:, ::-1]  # first blocked at or after j
    following = np.concatenate([nearest[:, 1:], np.full((a.shape[0], 1), n)], axis=1)
    run = following - np.arange(n) - 1
    if dx + dy < 0:
        run = run[:, ::-1]
    return run if dy == 0 else run.T


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a
