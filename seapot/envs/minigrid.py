"""MiniGrid as a SEAPoT env: a wrapper that states the contract (docs/envs.md) for a MiniGrid layout.

Needs the `minigrid` extra (`pip install -e '.[minigrid]'`). `MiniGridAdapter(env)` gives:

- the state index `((y * W) + x) * 4 + dir` (MiniGrid's dir: 0 east, 1 south, 2 west, 3 north);
  the layout is the task, so nothing else is in the state;
- the same layout every episode: reset always regenerates the grid with `layout_seed`
  (FourRooms and the crossings draw a new grid per seed), then re-applies the edits;
- actions: MiniGrid's seven, of which left, right and forward are the navigation actions;
  pick up, drop, toggle and done do nothing here (the index has no inventory or door state,
  so letting them change the grid would break the model); so doors that are closed but not
  locked start open, locked ones are walls, and layouts that need a key (DoorKey, Unlock,
  KeyCorridor) cannot be solved through this adapter;
- rewards: -1 a step, +20 on the goal (success), -100 in lava (failure; the episode ends), as
  in the paper and voxelhome. MiniGrid's own reward shrinks with the step count, which no
  state-indexed model can hold;
- a vector sensor, computed from the grid (exact, no occlusion): "distance" (free cells ahead
  + 0.5, the paper's delta), "rays" (ahead, left, right) or "view" (the egocentric 7x7
  window of MiniGrid object indices: 0 outside, 1 free, 2 blocking, 4 open door, 8 goal,
  9 lava), optionally with Gaussian noise;
- a simulator (`restore(state)`) from which `SourceKnowledge.from_model` builds the source
  model, and `standable_states()` (walls, closed doors, lava and the goal are new ground);
- edits in Python (`edit("wall", [(x, y)])`; kinds in `EDITS`), kept across resets.

`to_plan` turns a layout into a voxelhome plan, so scenario files (`[world] minigrid = ...`)
and `seapot serve` can use MiniGrid layouts.
"""

from __future__ import annotations

from typing import Any, Iterable

import gymnasium as gym
import numpy as np

from seapot.exceptions import ConfigError

LEFT, RIGHT, FORWARD, DONE = 0, 1, 2, 6
DIR_VEC = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)])  # MiniGrid's DIR_TO_VEC
OUTSIDE, FREE, BLOCKING, OPEN_DOOR, GOAL, LAVA = 0, 1, 2, 4, 8, 9  # MiniGrid's object indices
SENSORS = ("distance", "rays", "view")
EDITS = ("wall", "lava", "empty", "door", "closed_door", "goal")
VIEW = 7


def _require_minigrid():
    try:
        import minigrid  # noqa: F401
    except ImportError:
        raise ConfigError("MiniGrid is not installed; install the extra: pip install -e '.[minigrid]'") from None


def layout_kinds(grid) -> np.ndarray:
    """(W, H) uint8 kinds of a MiniGrid grid's cells (the module's object indices)."""
    kinds = np.full((grid.width, grid.height), FREE, np.uint8)
    for x in range(grid.width):
        for y in range(grid.height):
            obj = grid.get(x, y)
            if obj is None or obj.type == "floor":
                continue
            if obj.type in ("goal", "lava"):
                kinds[x, y] = GOAL if obj.type == "goal" else LAVA
            elif obj.type == "door" and obj.is_open:
                kinds[x, y] = OPEN_DOOR
            elif not obj.can_overlap():
                kinds[x, y] = BLOCKING
    return kinds


class Layout:
    """The tables of one layout, over all states: forward moves and sensor readings."""

    def __init__(self, kinds: np.ndarray, sensor: str) -> None:
        self.kinds = kinds
        W, H = kinds.shape
        self.width, self.height, self.n_states = W, H, W * H * 4
        x, y, d = (a.ravel() for a in np.meshgrid(np.arange(W), np.arange(H), np.arange(4), indexing="xy"))
        order = np.argsort((y * W + x) * 4 + d)  # rows in state order
        self.x, self.y, self.d = x[order], y[order], d[order]
        self.ground = np.isin(kinds, (FREE, OPEN_DOOR))
        self.passable = self.ground | np.isin(kinds, (GOAL, LAVA))
        self.range = float(max(W, H)) + 0.5
        self.readings = self._readings(sensor)
        self.readings.flags.writeable = False

    def _kind(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        inside = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
        return np.where(inside, self.kinds[np.clip(x, 0, self.width - 1), np.clip(y, 0, self.height - 1)], OUTSIDE)

    def _ray(self, d: np.ndarray) -> np.ndarray:
        """Free cells from each state's cell in direction d before anything else, + 0.5."""
        dx, dy = DIR_VEC[d, 0], DIR_VEC[d, 1]
        alive, run = np.ones(self.n_states, bool), np.zeros(self.n_states)
        for k in range(1, max(self.width, self.height)):
            alive &= np.isin(self._kind(self.x + k * dx, self.y + k * dy), (FREE, OPEN_DOOR))
            run += alive
        return np.minimum(run + 0.5, self.range)

    def _readings(self, sensor: str) -> np.ndarray:
        if sensor == "distance":
            return self._ray(self.d)[:, None]
        if sensor == "rays":
            return np.stack([self._ray(self.d), self._ray((self.d + 3) % 4), self._ray((self.d + 1) % 4)], axis=1)
        fwd, right = DIR_VEC[self.d], DIR_VEC[(self.d + 1) % 4]
        i, j = np.meshgrid(np.arange(VIEW), np.arange(VIEW) - VIEW // 2, indexing="ij")
        cx = self.x[:, None] + i.ravel() * fwd[:, :1] + j.ravel() * right[:, :1]
        cy = self.y[:, None] + i.ravel() * fwd[:, 1:] + j.ravel() * right[:, 1:]
        return self._kind(cx, cy).astype(np.float64)

    def state(self, x: int, y: int, d: int) -> int:
        return (int(y) * self.width + int(x)) * 4 + int(d)

    def table(self, step_reward: float, success_reward: float, hazard_reward: float):
        """The exact dynamics as (S, 7, 1) arrays next_state, prob, reward, done; rows of
        states that are not standable stay empty, as a simulator would leave them."""
        S = self.n_states
        s = np.arange(S)
        nxt = np.repeat(s[:, None], 7, axis=1)
        reward = np.full((S, 7), float(step_reward))
        done = np.zeros((S, 7), bool)
        nxt[:, LEFT] = s - self.d + (self.d + 3) % 4
        nxt[:, RIGHT] = s - self.d + (self.d + 1) % 4
        fx, fy = self.x + DIR_VEC[self.d, 0], self.y + DIR_VEC[self.d, 1]
        front = self._kind(fx, fy)
        moves = np.isin(front, (FREE, OPEN_DOOR, GOAL, LAVA))
        nxt[moves, FORWARD] = (fy[moves] * self.width + fx[moves]) * 4 + self.d[moves]
        for kind, r in ((GOAL, success_reward), (LAVA, hazard_reward)):
            reward[front == kind, FORWARD] = r
            done[front == kind, FORWARD] = True
        acts = self.ground[self.x, self.y]
        prob = np.where(acts[:, None], 1.0, 0.0) * np.ones((1, 7))
        nxt = np.where(acts[:, None], nxt, 0)
        reward, done = np.where(acts[:, None], reward, 0.0), done & acts[:, None]
        return nxt[..., None], prob[..., None], reward[..., None], done[..., None]


class MiniGridAdapter(gym.Wrapper):
    """A MiniGrid env with SEAPoT's env contract; see the module docstring.

    Args:
        env: a MiniGrid env (`gym.make("MiniGrid-FourRooms-v0")`), wrappers allowed.
        layout_seed: the seed every reset generates the grid with.
        sensor: "distance", "rays" or "view".
        sensor_noise: std of Gaussian noise added to each reading (0: exact, as MiniGrid is).
        start: "layout" (MiniGrid's own start for the layout) or "random" (a random standable
            pose, drawn from the reset seed's generator).
        edits: (kind, [(x, y), ...]) pairs applied after every reset.

    Raises:
        ConfigError: not a MiniGrid env, an unknown sensor, start or edit.
    """

    navigation_actions = (LEFT, RIGHT, FORWARD)
    task_actions = (LEFT, RIGHT, FORWARD)
    step_reward = -1.0
    success_reward = 20.0
    hazard_reward = -100.0

    def __init__(self, env: gym.Env, *, layout_seed: int = 0, sensor: str = "rays",
                 sensor_noise: float = 0.0, start: str = "layout",
                 edits: Iterable[tuple[str, Any]] = ()) -> None:
        _require_minigrid()
        from minigrid.minigrid_env import MiniGridEnv

        if not isinstance(env.unwrapped, MiniGridEnv):
            raise ConfigError(f"MiniGridAdapter wraps MiniGrid envs; got {type(env.unwrapped).__name__}")
        if sensor not in SENSORS:
            raise ConfigError(f"MiniGridAdapter: unknown sensor {sensor!r}; sensors: {', '.join(SENSORS)}")
        if start not in ("layout", "random"):
            raise ConfigError(f"MiniGridAdapter: start must be 'layout' or 'random', got {start!r}")
        if sensor_noise < 0:
            raise ConfigError(f"MiniGridAdapter: sensor_noise must be >= 0, got {sensor_noise}")
        super().__init__(env)
        self.base = env.unwrapped
        self.layout_seed, self.sensor, self.sensor_noise, self.start = int(layout_seed), sensor, float(sensor_noise), start
        self.edits: list[tuple[str, tuple[tuple[int, int], ...]]] = []
        self._rng = np.random.default_rng(self.layout_seed)
        self._layouts: dict[bytes, Layout] = {}
        self.env.reset(seed=self.layout_seed)
        self._open_doors()
        self.start_pose = (*map(int, self.base.agent_pos), int(self.base.agent_dir))
        for kind, cells in edits:
            self.edit(kind, cells)
        self.layout = self._sync()
        self.n_states = self.layout.n_states
        self.sensor_range = self.layout.range

    # -- the contract --------------------------------------------------------------------------
    def sensor_readings(self, states: np.ndarray) -> np.ndarray:
        """(k, F) exact readings in `states` (current layout)."""
        return self.layout.readings[np.asarray(states, dtype=np.int64)]

    def standable_states(self) -> np.ndarray:
        """bool (S,): poses on free ground (not walls, closed doors, lava or the goal)."""
        lay = self.layout
        return lay.ground[lay.x, lay.y]

    def goal_states(self) -> np.ndarray:
        """bool (S,): poses on the goal, where ending is success."""
        lay = self.layout
        return lay.kinds[lay.x, lay.y] == GOAL

    def transition_table(self):
        """The current layout's exact model (the contract's tabular model; `restore` is the
        simulator that the same model can be stepped out of)."""
        from types import SimpleNamespace

        nxt, prob, reward, done = self.layout.table(self.step_reward, self.success_reward, self.hazard_reward)
        return SimpleNamespace(next_state=nxt, prob=prob, reward=reward, done=done)

    def restore(self, state: int) -> None:
        """Put the agent in `state` (the contract's simulator: `SourceKnowledge.from_model`)."""
        lay = self.layout
        self.base.agent_pos, self.base.agent_dir = (int(lay.x[state]), int(lay.y[state])), int(lay.d[state])
        self.base.step_count = 0

    def successor_if_open(self, states: np.ndarray, action: int) -> np.ndarray:
        """Where `action` would lead from each of `states` if the cell ahead were free: for
        forward, the cell ahead with the same direction (-1 outside the grid); -1 for every
        other action (the contract's hook for hoping a wall is gone, `seapot.widening`)."""
        states = np.asarray(states, dtype=np.int64)
        out = np.full(states.shape, -1, np.int64)
        if action != FORWARD:
            return out
        lay, W, H = self.layout, self.base.width, self.base.height
        d = lay.d[states]
        x, y = lay.x[states] + DIR_VEC[d, 0], lay.y[states] + DIR_VEC[d, 1]
        inside = (x >= 0) & (x < W) & (y >= 0) & (y < H)
        ahead = ((np.where(inside, y, 0) * W) + np.where(inside, x, 0)) * 4 + d
        return np.where(inside, ahead, -1)

    def state_cells(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64)
        return np.stack([self.layout.x[states], self.layout.y[states]], axis=-1)

    def goal_cell(self, state: int) -> tuple[int, int]:
        x, y = np.argwhere(self.layout.kinds == GOAL)[0]
        return int(x), int(y)

    @property
    def state(self) -> int:
        return self.layout.state(*self.base.agent_pos, self.base.agent_dir)

    # -- edits ---------------------------------------------------------------------------------
    def edit(self, kind: str, cells: Any) -> None:
        """Change the layout now and after every reset: `kind` on each of `cells` ((x, y) or a list).

        Raises:
            ConfigError: an unknown kind, a cell outside the grid, or a blocking edit where
                the agent stands.
        """
        if kind not in EDITS:
            raise ConfigError(f"MiniGrid edit: unknown kind {kind!r}; kinds: {', '.join(EDITS)}")
        cells = [cells] if len(cells) == 2 and np.isscalar(cells[0]) else list(cells)
        cells = tuple((int(x), int(y)) for x, y in cells)
        W, H = self.base.width, self.base.height
        for x, y in cells:
            if not (0 <= x < W and 0 <= y < H):
                raise ConfigError(f"MiniGrid edit {kind}: cell ({x}, {y}) is outside the {W} x {H} grid")
            if kind in ("wall", "closed_door") and (x, y) == tuple(self.base.agent_pos):
                raise ConfigError(f"MiniGrid edit {kind}: the agent stands at ({x}, {y})")
        self.edits.append((kind, cells))
        self._apply(kind, cells)
        if hasattr(self, "layout"):
            self.layout = self._sync()

    def _apply(self, kind: str, cells: tuple[tuple[int, int], ...]) -> None:
        from minigrid.core.world_object import Door, Goal, Lava, Wall

        make = {"wall": Wall, "lava": Lava, "empty": lambda: None, "goal": Goal,
                "door": lambda: Door("yellow", is_open=True),
                "closed_door": lambda: Door("yellow", is_locked=True)}[kind]
        for x, y in cells:
            self.base.grid.set(x, y, make())

    def _open_doors(self) -> None:
        """Open every closed door that is not locked: toggling does nothing here, and an open
        door is where MiniGrid's closed one takes a step to pass (MultiRoom); locked doors stay
        shut, as walls."""
        grid = self.base.grid
        for obj in grid.grid:
            if obj is not None and obj.type == "door" and not obj.is_locked:
                obj.is_open = True

    def _sync(self) -> Layout:
        kinds = layout_kinds(self.base.grid)
        key = kinds.tobytes()
        if key not in self._layouts:
            self._layouts[key] = Layout(kinds, self.sensor)
        return self._layouts[key]

    # -- gymnasium -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, _ = self.env.reset(seed=self.layout_seed, options=options)  # the same grid every time
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._open_doors()
        for kind, cells in self.edits:
            self._apply(kind, cells)
        self.layout = self._sync()
        if self.start == "random":
            free = np.flatnonzero(self.standable_states())
            self.restore(int(free[self._rng.integers(free.size)]))
            obs = self.base.gen_obs()
        elif not self.layout.ground[tuple(self.base.agent_pos)]:
            raise ConfigError(f"MiniGrid: the start cell {tuple(self.base.agent_pos)} is not free ground "
                              "after the edits; use start='random' or edit elsewhere")
        return obs, self._info()

    def step(self, action):
        a = int(action)
        if not 0 <= a < 7:
            raise ValueError(f"invalid action {action!r}; actions are 0..6 (left, right, forward, pickup, "
                             "drop, toggle, done)")
        obs, _, terminated, truncated, _ = self.env.step(a if a in self.navigation_actions else DONE)
        info, reward = self._info(), self.step_reward
        if terminated:
            on_goal = self.layout.kinds[tuple(self.base.agent_pos)] == GOAL
            reward = self.success_reward if on_goal else self.hazard_reward
            info["success" if on_goal else "hazard"] = True
        return obs, reward, terminated, truncated, info

    def _info(self) -> dict[str, Any]:
        s = self.state
        reading = self.layout.readings[s]
        if self.sensor_noise > 0:
            reading = np.clip(reading + self.sensor_noise * self._rng.standard_normal(reading.shape),
                              0.0, self.sensor_range)
        return {"state": s, "sensor": reading}


def make(env_id: str, **kwargs: Any) -> MiniGridAdapter:
    """`MiniGridAdapter(gym.make(env_id))` with the adapter's keyword arguments."""
    _require_minigrid()
    import minigrid  # noqa: F401  (registers the MiniGrid-* ids)

    return MiniGridAdapter(gym.make(env_id), **kwargs)


def to_plan(kinds: np.ndarray) -> list[str]:
    """A voxelhome ASCII plan of a layout ('#' blocking, '.' floor, 'D' open door, 'L' lava,
    '*' the goal landmark), rows north to south, in MiniGrid's own (x, y)."""
    chars = {OUTSIDE: "#", FREE: ".", BLOCKING: "#", OPEN_DOOR: "D", GOAL: "*", LAVA: "L"}
    return ["".join(chars[int(kinds[x, y])] for x in range(kinds.shape[0])) for y in range(kinds.shape[1])]


def to_world(adapter: MiniGridAdapter, name: str = "minigrid"):
    """The adapter's current layout as a voxelhome `World` (walls, lava, doorways, the goal as
    the landmark "goal"), and its start pose in voxelhome's headings: for `seapot serve` and
    scenario files. Returns (world, (x, y, heading))."""
    from voxelhome.house import House

    world = House(name=name, plan=to_plan(adapter.layout.kinds), landmarks={"*": "goal"}).build()
    x, y, d = adapter.start_pose
    return world, (x, y, voxelhome_heading(d))


def voxelhome_heading(direction: int) -> int:
    """voxelhome's heading (0 north, 1 east, 2 south, 3 west) of a MiniGrid dir (0 east ...)."""
    return (int(direction) + 1) % 4
