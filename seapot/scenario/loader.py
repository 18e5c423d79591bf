"""The scenario loader: TOML tables to a validated `Scenario`, every problem named by key path.

Order matters for good messages: the world is built first, so that the task is checked
against its landmarks, edits and events against its cells, and the whole is simulated (source
and target edits, then every scripted event in time order on a copy of the target) before a
run could meet a problem. Last, `seapot.scenario.budget.check_budget` refuses what `seapot run
--quick` could not finish in bounded time and memory; `validate` and `run` both load through
here, so the limits (seapot.scenario.limits, docs/security.md) are one definition. The
format itself is documented in docs/scenarios.md.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import re
import textwrap
import warnings
from pathlib import Path
from typing import Any


from seapot.change import SIGNALS
from seapot.scenario.budget import check_budget, quick_learn_episodes
from seapot.scenario.limits import EVENTS_MAX_MB, EVENTS_MB_LIMIT
from seapot.scenario.reader import apply_override, parse_toml, read_text
from seapot.scenario.schema import (
    ScenarioError,
    Section,
    check_int,
    closest,
    got,
    heading_of,
    is_int,
    is_number,
    show,
)
from seapot.scenario.spec import (
    METRICS,
    Bound,
    ChangeCheck,
    Difference,
    Edit,
    Expectations,
    RunSettings,
    Scenario,
    ScriptedEvent,
)
from voxelhome.blocks import BLOCKS_MOVEMENT, BY_NAME
from voxelhome.errors import TaskError, VoxelHomeError, WorldEditError
from voxelhome.tasks import make_task, state_count

TOP_KEYS = ("name", "title", "description", "world", "task", "source", "target", "events", "agent",
            "run", "expect")
WORLD_KEYS = ("house", "plan", "legend", "landmarks", "height", "malmo", "margin", "minigrid", "layout_seed",
              "slip", "sensor_noise")
TASK_KEYS = {"navigate": ("kind", "goal", "goals", "start", "max_steps"),
             "pick_and_place": ("kind", "item", "from", "to", "places", "start", "max_steps")}
RUN_KEYS = ("runs", "episodes", "compare", "compare_episodes", "quick", "events", "events_max_mb")
QUICK_KEYS = ("runs", "episodes", "compare_episodes", "learn_episodes")
CHANGE_KEYS = ("cell", "near", "within_steps", "after_event", "signal")
BOUND_KEYS = tuple(f"{m}_{op}" for m in METRICS for op in ("at_least", "at_most"))
FLAGS = ("local_goals_in_frontier", "exploration_in_subspace")
MAX_SIDE = 128  # cells per side of a drawn plan
MAX_STATES = 2_000_000  # a tabular model beyond this would not fit a laptop's memory
PLACEABLE = sorted(n for n in BY_NAME if n not in ("air", "unknown"))


def load_scenario(path: str | os.PathLike, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read and validate a scenario file.

    Args:
        path: the .toml file; relative paths inside it (a Malmo mission) are relative to it.
        overrides: `key.path=value` strings applied before validation (the CLI's `--set`).

    Raises:
        ScenarioError: anything wrong with the file, naming the file, the key and what is accepted.
    """
    text = read_text(path)
    return load_scenario_text(text, str(path), base_dir=Path(path).resolve().parent, overrides=overrides)


def load_scenario_text(text: str, path: str = "<string>", base_dir: str | os.PathLike | None = None,
                       overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """A scenario from TOML text (`path` is only used in messages and for the default name)."""
    data = parse_toml(text, path)
    for assignment in overrides:
        apply_override(data, assignment)
    return load_scenario_dict(data, path, base_dir)


def load_scenario_dict(data: Any, path: str = "<string>", base_dir: str | os.PathLike | None = None) -> Scenario:
    """A scenario from parsed TOML (a dict as `tomllib` returns it)."""
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    try:
        scenario = _Loader(data, path, base).load()
    except RecursionError:
        raise ScenarioError(path, "", "nested too deeply") from None
    return dataclasses.replace(scenario, tables=copy.deepcopy(data), base_dir=base)


class _Loader:
    def __init__(self, data: Any, path: str, base_dir: Path) -> None:
        self.path, self.base_dir = path, base_dir
        self.top = Section(data, "", path)
        self.warnings: list[str] = []
        self.mission = None  # the Malmo mission of world.malmo, for task.goal = "mission"
        self.quick_learn_given = False  # [run.quick] learn_episodes is the file's (else capped to fit)

    def load(self) -> Scenario:
        top = self.top
        top.allow(TOP_KEYS, "table or key")
        stem = Path(self.path).stem if self.path != "<string>" else "scenario"
        name = top.string("name", re.sub(r"[^\w.-]", "_", stem) or "scenario")
        if not re.fullmatch(r"[\w.-]+", name) or name in (".", ".."):
            raise top.error("name", f"must be a plain name of letters, digits, '_', '-' and '.' (it names the "
                                    f"output folder), got {show(name)}")
        title = top.string("title", name)
        description = top.string("description", "")

        base, world_source, env_options, mission_start = self.world(top.table("world"), name)
        task, start, max_steps = self.task(top.table("task"), base, mission_start)
        if max_steps is not None:
            env_options["max_steps"] = max_steps
        places = _task_cells(task, base)
        source = self.difference(top.table("source", {}), "source", base, start, places)
        target = self.difference(top.table("target", {}), "target", base, start, places)
        source_world = source.apply(base.copy())
        target_world = target.apply(base.copy())
        method, params, seed, config = self.agent(top.table("agent", {}))
        run, quick = self.run_settings(top.table("run", {}), method, source.learn_episodes)
        events = self.events(top.array("events", []), target_world, task, start, places, run, quick)
        expect = self.expectations(top.table("expect", {}), method, run, events, target_world)
        for label, world in (("source", source_world), ("target", target_world)):
            self.check_task(label, world, task, start, env_options)
        scenario = Scenario(Path(self.path), name, title, description.strip(), world_source, task, start,
                            env_options, source, target, events, method, params, seed, run, quick, expect, base,
                            source_world, target_world, tuple(self.warnings), config=config)
        # what `run --quick` could not finish in bounded time and memory (its source learning shortened to fit)
        return check_budget(scenario, self.quick_learn_given)

    # -- [world] ------------------------------------------------------------------------------
    def world(self, sec: Section, name: str):
        sec.allow(WORLD_KEYS)
        given = [k for k in ("house", "plan", "malmo", "minigrid") if sec.has(k)]
        if len(given) != 1:
            problem = "needs one of" if not given else f"has {' and '.join(given)}; give only one of"
            raise ScenarioError(self.path, "world", f"{problem}: house = \"household\" (a built-in house), "
                                "plan = [...] (an ASCII floor plan), malmo = \"mission.xml\" (a Malmo mission) "
                                "or minigrid = \"MiniGrid-FourRooms-v0\" (a MiniGrid layout)")
        if given[0] != "plan":
            for key in ("legend", "landmarks", "height"):
                if sec.has(key):
                    raise sec.error(key, f"only goes with world.plan (the {given[0]} brings its own)")
        if given[0] != "malmo" and sec.has("margin"):
            raise sec.error("margin", "only goes with world.malmo (cells of open ground kept around the mission)")
        if given[0] != "minigrid" and sec.has("layout_seed"):
            raise sec.error("layout_seed", "only goes with world.minigrid (the seed its layout is generated with)")
        slip = 0.0 if given[0] == "minigrid" else 0.2  # MiniGrid's moves are exact
        options = {"slip": sec.number("slip", slip, 0.0, 1.0), "sensor_noise": sec.number("sensor_noise", 0.1, 0.0, 10.0)}
        start = None
        if given[0] == "house":
            from voxelhome.houses import HOUSES

            house = sec.string("house", choices=HOUSES)
            world = HOUSES[house].build()
        elif given[0] == "plan":
            world = self.plan(sec, name)
        elif given[0] == "minigrid":
            world, start, options["max_steps"] = self.minigrid(sec, name)
        else:
            world, start = self.malmo(sec)
        return world, given[0], options, start

    def plan(self, sec: Section, name: str):
        from voxelhome.house import House

        raw = sec.raw("plan")
        if isinstance(raw, str):
            rows = [r.rstrip() for r in textwrap.dedent(raw).strip("\n").splitlines()]
        elif isinstance(raw, list):
            rows = sec.strings("plan")
        else:
            raise sec.error("plan", f"expected an array of row strings or a multi-line string, {got(raw)}")
        if not rows or not any(rows):
            raise sec.error("plan", "is empty; draw the house one row per line, north at the top")
        widths = [len(r) for r in rows]
        if len(set(widths)) > 1:
            first = widths[0]
            bad = next(i for i, w in enumerate(widths) if w != first)
            raise sec.error("plan", f"rows must all have the same length: row 0 has {first} characters, "
                                    f"row {bad} has {widths[bad]} ({show(rows[bad])})")
        if len(rows) > MAX_SIDE or widths[0] > MAX_SIDE:
            raise sec.error("plan", f"is {widths[0]} x {len(rows)} cells; plans are at most {MAX_SIDE} per side")
        legend = self.char_table(sec, "legend", block=True)
        landmarks = self.char_table(sec, "landmarks", block=False)
        height = sec.integer("height", 3, 3, 16)
        try:
            return House(name=name, plan=rows, landmarks=landmarks, legend=legend, height=height).build()
        except VoxelHomeError as exc:
            raise sec.error("plan", str(exc).replace(f"house {name!r}: ", "")) from None

    def char_table(self, sec: Section, key: str, block: bool) -> dict[str, str]:
        table = sec.table(key, {})
        if isinstance(table, dict):
            return table
        out = {}
        for ch, value in table.data.items():
            if len(ch) != 1:
                raise table.error(ch, "keys are single plan characters, e.g. \"X\" = \"obstacle\"")
            if not isinstance(value, str):
                raise table.error(ch, f"expected a {'block' if block else 'landmark'} name, {got(value)}")
            if block and value not in BY_NAME:
                raise table.error(ch, f"unknown block {value!r}{closest(value, BY_NAME)}; blocks: {', '.join(sorted(BY_NAME))}")
            if not block and not value:
                raise table.error(ch, "a landmark needs a name")
            out[ch] = value
        return out

    def malmo(self, sec: Section):
        from voxelhome.malmo import MAX_SIDE, MalmoImportWarning, load_mission

        rel = sec.string("malmo")
        full = (self.base_dir / rel) if not Path(rel).is_absolute() else Path(rel)
        try:  # a FIFO, device or directory is refused by load_mission, which names what it is
            found = os.path.lexists(full)
        except (OSError, ValueError):  # a name the file system cannot hold
            found = False
        if not found:
            try:
                near = sorted(p.name for p in full.parent.glob("*.xml")) if full.parent.is_dir() else []
            except (OSError, ValueError):
                near = []
            listing = f"; missions in {full.parent}: {', '.join(near)}" if near else ""
            raise sec.error("malmo", f"mission file {show(rel)} not found (looked for {_short(str(full))}; "
                                     f"paths are relative to the scenario file){listing}")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MalmoImportWarning)
            try:
                mission = load_mission(full, margin=sec.integer("margin", 0, 0, MAX_SIDE))
            except VoxelHomeError as exc:
                raise sec.error("malmo", str(exc)) from None
        self.warnings.extend(str(w.message) for w in caught if issubclass(w.category, MalmoImportWarning))
        self.mission = mission
        return mission.world, mission.start

    def minigrid(self, sec: Section, name: str):
        """A MiniGrid layout as a voxelhome world: its walls, lava and doors, the goal as the
        landmark "goal", its start pose and its step limit (seapot.envs.minigrid.to_world)."""
        from seapot.exceptions import ConfigError

        env_id = sec.string("minigrid")
        seed = sec.integer("layout_seed", 0, 0, 2**31 - 1)
        try:
            import gymnasium as gym

            from seapot.envs.minigrid import make, to_world

            adapter = make(env_id, layout_seed=seed)
        except ConfigError as exc:
            raise sec.error("minigrid", str(exc)) from None
        except gym.error.Error as exc:
            raise sec.error("minigrid", f"{show(env_id)} is not a MiniGrid env id ({exc})") from None
        world, start = to_world(adapter, name)
        return world, start, int(adapter.base.max_steps)

    # -- [task] -------------------------------------------------------------------------------
    def task(self, sec: Section, world, mission_start):
        landmarks = list(world.landmarks)
        if not sec.has("kind"):  # a typo must not be mistaken for a missing kind
            sec.allow(dict.fromkeys(TASK_KEYS["navigate"] + TASK_KEYS["pick_and_place"]), "key of [task]")
        if sec.has("kind"):
            kind = sec.string("kind", choices=TASK_KEYS)
        elif any(sec.has(k) for k in ("item", "from", "to", "places")):
            kind = "pick_and_place"
        elif any(sec.has(k) for k in ("goal", "goals")):
            kind = "navigate"
        else:
            raise ScenarioError(self.path, "task", "say what to do: kind = \"navigate\" with goal = \"<landmark>\", "
                                "or kind = \"pick_and_place\" with item, from and to")
        sec.allow(TASK_KEYS[kind], f"key for a {kind} task")
        if not landmarks:
            raise ScenarioError(self.path, "task", "the world has no landmarks to go to; mark some in "
                                "world.plan with world.landmarks")

        if kind == "navigate" and sec.raw("goal", None) == "mission":  # the Malmo mission's own task
            if self.mission is None or sec.has("goals"):
                raise sec.error("goal", '"mission" is a Malmo mission\'s own goal: it needs world.malmo, and no task.goals')
            try:
                task = self.mission.task()
            except VoxelHomeError as exc:
                raise sec.error("goal", str(exc)) from None
        elif kind == "navigate":
            task = {"kind": "navigate", "goal": sec.string("goal", None), "goals": sec.strings("goals", None)}
            if task["goal"] is None and task["goals"] is None:
                raise ScenarioError(self.path, "task.goal", f"missing; navigate needs goal = \"<landmark>\" "
                                    f"(landmarks: {', '.join(landmarks)}) or goals = [...]")
        else:
            pickable = sorted(b.name for b in BY_NAME.values() if b.pickable)
            task = {"kind": "pick_and_place", "item": sec.string("item", "cup", choices=pickable),
                    "places": sec.strings("places", None), "source": sec.string("from", None),
                    "destination": sec.string("to", None)}
        try:  # voxelhome's rules; only the words and the key path are the file's
            places, goals = make_task({k: v for k, v in task.items() if v is not None}).resolve(landmarks)
        except TaskError as exc:
            raise self.task_error(exc, landmarks) from None
        start = self.start(sec, world, mission_start)
        max_steps = sec.integer("max_steps", None, 1, 1_000_000)
        n_states = state_count(world.n_cells, places, goals)
        if n_states > MAX_STATES:
            raise ScenarioError(self.path, "task", f"{n_states:,} states ({world.width}x{world.depth} cells x 4 headings "
                                f"x task variables); at most {MAX_STATES:,} fit a tabular model")
        return {k: v for k, v in task.items() if v is not None}, start, max_steps

    def task_error(self, exc: TaskError, landmarks: list[str]) -> ScenarioError:
        """voxelhome's verdict on the task, said at the file's key ("task.to", "task.places[1]")."""
        name, _, index = exc.field.partition("[")
        key = "task." + {"source": "from", "destination": "to"}.get(name, name) + (f"[{index}" if index else "")
        value = exc.value
        if not exc.field:
            return ScenarioError(self.path, "task", str(exc))
        if isinstance(value, str) and value not in landmarks:
            return ScenarioError(self.path, key, f"unknown landmark {value!r}{closest(value, landmarks)}; "
                                                 f"landmarks of this world: {', '.join(landmarks)}")
        if name == "destination" and "both" in str(exc):
            return ScenarioError(self.path, key, f"is the same place as task.from ({value!r}); the item must move")
        return ScenarioError(self.path, key, str(exc).split(": ", 1)[-1])

    def start(self, sec: Section, world, mission_start):
        value = sec.raw("start", "mission" if mission_start is not None else "random")
        if value == "random":
            return None
        if value == "mission" and mission_start is not None:
            return tuple(int(v) for v in mission_start)
        if not isinstance(value, list) or len(value) != 3:
            extra = ", \"mission\" (the mission's start)" if mission_start is not None else ""
            raise sec.error("start", f"expected [x, y, heading] (e.g. [2, 7, \"east\"]) or \"random\"{extra}, {got(value)}")
        x = check_int(value[0], self.path, "task.start[0]")
        y = check_int(value[1], self.path, "task.start[1]")
        heading = heading_of(value[2], self.path, "task.start[2]")
        self.inside(world, (x, y), "task.start")
        if world.is_blocked(x, y):
            raise sec.error("start", f"({x}, {y}) is blocked by {_block_name(world, x, y)} in the base world")
        return x, y, heading

    # -- [source] / [target] ------------------------------------------------------------------
    def difference(self, sec: Any, label: str, base, start, places) -> Difference:
        if isinstance(sec, dict):
            return Difference()
        allowed = ("add", "remove", "block") + (("learn_episodes",) if label == "source" else ())
        sec.allow(allowed, f"key of [{label}]")
        block = self.block(sec, "block")
        edits: list[Edit] = []
        for action in ("remove", "add"):  # removals first, so a moved sofa can reuse its cells
            for key, cell, blk in self.cells(sec, action, base, block if action == "add" else None):
                edits.append(Edit(action, cell[0], cell[1], blk, key))
        world = base.copy()
        for e in edits:
            self.edit(world, e.action, (e.x, e.y), e.block, e.key, start, places, at_start=True)
        learn = sec.integer("learn_episodes", None, 1, 100_000) if label == "source" else None
        return Difference(tuple(edits), learn)

    def block(self, sec: Section, key: str) -> str:
        name = sec.string(key, "obstacle")
        if name not in PLACEABLE:
            raise sec.error(key, f"unknown block {name!r}{closest(name, PLACEABLE)}; blocks: {', '.join(PLACEABLE)}")
        return name

    def cells(self, sec: Section, key: str, world, block: str | None):
        """(key path, (x, y), block) for `key` = one cell [x, y] or an array of cells.

        With `block` given (additions) a cell may name its own block as a third element."""
        value = sec.raw(key, None)
        if value is None:
            return []
        if not isinstance(value, list) or not value:
            raise sec.error(key, f"expected a cell [x, y] or an array of cells [[x, y], ...], {got(value)}")
        single = not isinstance(value[0], list)
        items = [(sec.sub(key), value)] if single else [(f"{sec.sub(key)}[{i}]", v) for i, v in enumerate(value)]
        out = []
        for where, item in items:
            out.append((where, *self.cell(item, where, world, block)))
        return out

    def cell(self, item: Any, where: str, world, block: str | None):
        form = "[x, y] or [x, y, \"block\"]" if block is not None else "[x, y]"
        if not isinstance(item, list) or len(item) not in ((2, 3) if block is not None else (2,)):
            raise ScenarioError(self.path, where, f"expected a cell {form}, {got(item)}")
        if not (is_int(item[0]) and is_int(item[1])):
            raise ScenarioError(self.path, where, f"a cell is two whole numbers {form}, {got(item)}")
        x, y = int(item[0]), int(item[1])
        self.inside(world, (x, y), where)
        blk = block
        if len(item) == 3:
            blk = item[2]
            if not isinstance(blk, str) or blk not in PLACEABLE:
                raise ScenarioError(self.path, where, f"unknown block {show(blk)}{closest(str(blk), PLACEABLE)}; "
                                    f"blocks: {', '.join(PLACEABLE)}")
        return (x, y), blk

    def inside(self, world, cell, where: str) -> None:
        x, y = cell
        if not world.inside(x, y):
            raise ScenarioError(self.path, where, f"cell ({x}, {y}) is outside the house {world.name!r} "
                                f"(x 0..{world.width - 1}, y 0..{world.depth - 1})")

    def edit(self, world, action: str, cell, block: str, where: str, start, places, at_start: bool) -> None:
        """Apply one edit to `world`, or raise naming the problem (what the run would meet)."""
        x, y = cell
        if action == "add" and BLOCKS_MOVEMENT[BY_NAME[block].id]:
            if at_start and start is not None and (x, y) == start[:2]:
                raise ScenarioError(self.path, where, f"({x}, {y}) is the agent's start cell (task.start); "
                                    f"adding {block} there would put it on the agent")
            for name, c in places.items():
                if c == (x, y):
                    raise ScenarioError(self.path, where, f"({x}, {y}) is the task's landmark {name!r}; a {block} "
                                        "there makes the task impossible")
        try:
            if action == "add":
                world.place(x, y, block)
            else:
                world.remove(x, y)
        except WorldEditError as exc:
            raise ScenarioError(self.path, where, str(exc).replace(f"{world.name}: ", "", 1)) from None

    # -- [[events]] ---------------------------------------------------------------------------
    def events(self, items: list, target, task, start, places, run: RunSettings, quick: RunSettings):
        events: list[ScriptedEvent] = []
        for i, raw in enumerate(items):
            sec = Section(raw, f"events[{i}]", self.path)
            sec.allow(("episode", "step", "add", "remove", "move_item", "block", "note"), "key of an event")
            episode = sec.integer("episode", lo=0, hi=10_000_000)
            step = sec.integer("step", 0, 0, 10_000_000)
            actions = [k for k in ("add", "remove", "move_item") if sec.has(k)]
            if len(actions) != 1:
                problem = "needs one of" if not actions else f"has {' and '.join(actions)}; give only one of"
                raise sec.error(None, f"{problem}: add = [x, y] (drop a block), remove = [x, y] (clear a cell), "
                                      "move_item = \"<place>\" (move the task's item)")
            action = actions[0]
            if sec.has("block") and action != "add":
                raise sec.error("block", "only goes with add")
            note = sec.string("note", "")
            if action == "move_item":
                place = self.item_place(sec, task, target)
                events.append(ScriptedEvent(i, episode, step, action, (), "obstacle", place, note))
            else:
                block = self.block(sec, "block") if action == "add" else "obstacle"
                cells = self.cells(sec, action, target, block if action == "add" else None)
                if action == "add" and any(blk != block for _, _, blk in cells):
                    raise sec.error("add", "an event adds one kind of block; set it with block = \"...\"")
                events.append(ScriptedEvent(i, episode, step, action, tuple(c for _, c, _ in cells), block, None, note))
        self.simulate(events, target, start, places, run)
        for ev in events:
            for label, settings in (("", run), (" (with --quick)", quick)):
                if ev.episode >= settings.episodes:
                    self.warnings.append(f"{ev.key}: episode {ev.episode} never comes{label}: a run has "
                                         f"{settings.episodes} episodes (0..{settings.episodes - 1})")
                    break
        return tuple(events)

    def simulate(self, events, target, start, places, run: RunSettings) -> None:
        """Apply the events in time order to a copy of the target, as a run will.

        Besides each edit's own checks, a fixed start cell must be free whenever an episode
        starts (after the events of earlier episodes and the step-0 events of its own)."""
        world = target.copy()
        ordered = sorted(events, key=lambda e: (e.episode, e.step, e.index))
        starts = sorted({e.episode for e in events} | {e.episode + 1 for e in events})
        starts = [b for b in starts if b < run.episodes]
        blame: dict[tuple[int, int], str] = {}
        pending = list(starts)
        for ev in [*ordered, None]:
            while pending and (ev is None or (ev.episode, ev.step) >= (pending[0], 1)):
                episode = pending.pop(0)
                if start is not None and world.is_blocked(*start[:2]):
                    where = blame.get(start[:2], "events")
                    raise ScenarioError(self.path, where, f"leaves the agent's start cell ({start[0]}, {start[1]}) "
                                        f"(task.start) blocked when episode {episode} starts; remove it again "
                                        "before then, or add it at another cell")
            if ev is None:
                break
            for j, cell in enumerate(ev.cells):
                where = f"{ev.key}.{ev.action}" + (f"[{j}]" if len(ev.cells) > 1 else "")
                self.edit(world, ev.action, cell, ev.block, where, start, places, at_start=ev.step == 0)
                blame[tuple(cell)] = where
        if start is not None and events:
            reach = world.reachable(tuple(start[:2]))
            for name, (x, y) in places.items():
                if not reach[x, y]:
                    self.warnings.append(f"events: after the last event, landmark {name!r} at ({x}, {y}) cannot be "
                                         f"reached from the start ({start[0]}, {start[1]})")

    def item_place(self, sec: Section, task, world) -> str:
        if task["kind"] != "pick_and_place":
            raise sec.error("move_item", "needs a pick_and_place task (this one is navigate)")
        allowed = task.get("places") or list(world.landmarks)
        place = sec.string("move_item")
        if place not in allowed:
            raise sec.error("move_item", f"unknown place {place!r}{closest(place, allowed)}; places: {', '.join(allowed)}")
        if place == task.get("destination"):
            raise sec.error("move_item", f"{place!r} is the task's destination (task.to); the item would already be there")
        return place

    # -- [agent] ------------------------------------------------------------------------------
    def agent(self, sec: Any):
        import dataclasses

        from seapot.registry import get_method, method_names, parse_params
        from seapot.exceptions import ConfigError

        if isinstance(sec, dict):
            sec = Section({}, "agent", self.path)
        names = method_names()
        method = sec.string("method", "seapot", choices=names)
        fields = {f.name: f for f in dataclasses.fields(get_method(method).params_class)}
        sec.allow(("method", "seed", *fields), f"parameter of method {method!r}")
        seed = sec.integer("seed", 0, 0, 2**63 - 1)
        params = {k: v for k, v in sec.data.items() if k not in ("method", "seed")}
        for key, value in params.items():
            _check_param(sec, key, value, fields[key].default)
        try:
            config = parse_params(method, params)  # kept: a run of the file's method parses nothing again
        except ConfigError as exc:
            key = next((k for k in params if repr(k) in str(exc) or f" {k} " in f" {exc} "), None)
            raise ScenarioError(self.path, sec.sub(key) if key else "agent", str(exc)) from None
        return method, params, seed, config

    # -- [run] --------------------------------------------------------------------------------
    def run_settings(self, sec: Any, method: str, learn: int | None):
        from seapot.registry import method_names

        if isinstance(sec, dict):
            sec = Section({}, "run", self.path)
        sec.allow(RUN_KEYS, "key of [run]")
        log = {"events": sec.boolean("events", True),
               "events_max_mb": sec.number("events_max_mb", EVENTS_MAX_MB, 0.001, EVENTS_MB_LIMIT)}
        runs = sec.integer("runs", 1, 1, 1000)
        episodes = sec.integer("episodes", 10, 1, 100_000)
        names = method_names()
        compare = tuple(sec.strings("compare", []))
        for i, name in enumerate(compare):
            if name not in names:
                raise ScenarioError(self.path, f"run.compare[{i}]", f"unknown method {name!r}{closest(name, names)}; "
                                    f"methods: {', '.join(names)}")
        if len(set(compare)) != len(compare):
            raise sec.error("compare", f"names a method twice: {show(list(compare))}")
        compare_eps = sec.integer("compare_episodes", None, 1, 100_000)
        full = RunSettings(runs, episodes, compare, compare_eps, learn, **log)
        q = sec.table("quick", {})
        if isinstance(q, dict):
            return full, RunSettings(1, min(episodes, 5), compare, None if compare_eps is None else min(compare_eps, 5),
                                     quick_learn_episodes(learn, None), **log)
        q.allow(QUICK_KEYS, "key of [run.quick]")
        self.quick_learn_given = q.has("learn_episodes")
        if q.has("learn_episodes") and not learn:
            raise q.error("learn_episodes", "only goes with [source] learn_episodes (the source is otherwise solved "
                                            "exactly, with nothing to learn)")
        quick = RunSettings(q.integer("runs", 1, 1, 1000), q.integer("episodes", min(episodes, 5), 1, 100_000),
                            compare, q.integer("compare_episodes", compare_eps, 1, 100_000),
                            quick_learn_episodes(learn, q.integer("learn_episodes", None, 1, learn or 1)), **log)
        return full, quick

    # -- [expect] -----------------------------------------------------------------------------
    def expectations(self, sec: Any, method: str, run: RunSettings, events, world) -> Expectations:
        from seapot.registry import method_names

        if isinstance(sec, dict):
            return Expectations()
        running = {method, *run.compare}
        if any(k.startswith("jump_start_") for k in sec.data):
            running.add("rmax")  # jump start is measured against it
        names = method_names()
        allowed = (*BOUND_KEYS, *FLAGS, "change_detected", *sorted(running))
        for key, value in sec.data.items():
            if key in names and key not in allowed:
                raise sec.error(key, f"method {key!r} is not run; add it to run.compare = [...] to check it")
        sec.allow(allowed, "check")
        bounds = self.bounds(sec)
        per_method = {}
        for name in sorted(running):
            sub = sec.table(name, None)
            if sub is None:
                continue
            sub.allow(BOUND_KEYS, f"check for method {name!r}")
            per_method[name] = self.bounds(sub)
        if method in per_method:
            bounds = bounds + per_method.pop(method)
        checks = []
        for i, raw in enumerate(sec.array("change_detected", [])):
            checks.append(self.change_check(Section(raw, f"expect.change_detected[{i}]", self.path), events, world))
        return Expectations(bounds, sec.boolean("local_goals_in_frontier", False),
                            sec.boolean("exploration_in_subspace", False), tuple(checks), per_method)

    def bounds(self, sec: Section) -> tuple[Bound, ...]:
        out = []
        for key in BOUND_KEYS:
            if sec.has(key):
                metric, _, op = key.rpartition("_at_")
                lo, hi = (0.0, 1.0) if metric == "success_rate" else (None, None)
                out.append(Bound(metric, f"at_{op}", sec.number(key, lo=lo, hi=hi), sec.sub(key)))
        return tuple(out)

    def change_check(self, sec: Section, events, world) -> ChangeCheck:
        sec.allow(CHANGE_KEYS, "key of a change_detected check")
        where = sec.sub("cell")
        x, y = self.cell(sec.raw("cell"), where, world, None)[0]
        after = sec.integer("after_event", None, 0, None)
        if after is not None and after >= len(events):
            raise sec.error("after_event", f"there is no events[{after}] (the file has {len(events)} event(s))")
        signal = sec.string("signal", None, choices=SIGNALS)
        return ChangeCheck(sec.key, (x, y), sec.integer("within_steps", lo=1, hi=100_000_000),
                           sec.integer("near", 0, 0, 1000), after, signal)

    # -- the whole ----------------------------------------------------------------------------
    def check_task(self, label: str, world, task, start, env_options) -> None:
        """The env accepts the task, and every task landmark is reachable from a fixed start."""
        from voxelhome.env import VoxelHomeEnv

        try:
            VoxelHomeEnv(house=world.copy(), task=dict(task), start=start, **env_options)
        except VoxelHomeError as exc:
            raise ScenarioError(self.path, "task", f"{exc} (in the {label} world)") from None
        if start is None:
            return
        if world.is_blocked(*start[:2]):
            raise ScenarioError(self.path, "task.start", f"({start[0]}, {start[1]}) is blocked in the {label} world")
        reach = world.reachable(tuple(start[:2]))
        for name, (x, y) in _task_cells(task, world).items():
            if not reach[x, y]:
                raise ScenarioError(self.path, "task", f"landmark {name!r} at ({x}, {y}) cannot be reached from the "
                                    f"start ({start[0]}, {start[1]}) in the {label} world ([{label}] edits applied)")


def _check_param(sec: Section, key: str, value: Any, default: Any) -> None:
    """A method parameter has the TOML type of its default (and a known name for `potential`)."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = is_int(value) and abs(value) < 2**31
    elif isinstance(default, float):
        ok = is_number(value) and abs(value) < 1e12
    elif isinstance(default, str):
        ok = isinstance(value, str)
    elif isinstance(default, tuple):
        ok = isinstance(value, list) and all(type(v) is type(d) and (not is_int(v) or abs(v) < 2**31)
                                             for v in value for d in default[:1])
    else:
        ok = True
    if not ok:
        raise sec.error(key, f"expected a value like {show(list(default) if isinstance(default, tuple) else default)}, {got(value)}")
    if key == "potential":
        from seapot.potentials import POTENTIALS

        if value not in POTENTIALS:
            raise sec.error(key, f"unknown potential {value!r}{closest(value, POTENTIALS)}; potentials: {', '.join(POTENTIALS)}")


def _short(text: str, limit: int = 200) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _block_name(world, x: int, y: int) -> str:
    from voxelhome.blocks import BLOCKS

    return BLOCKS[world.body_block(x, y)].name


def _task_cells(task: dict, world) -> dict[str, tuple[int, int]]:
    """The landmarks the task uses: its goals, or its places."""
    if task["kind"] == "navigate":
        names = task.get("goals") or [task["goal"]]
    else:
        names = task.get("places") or list(world.landmarks)
    return {n: world.landmarks[n] for n in names}
