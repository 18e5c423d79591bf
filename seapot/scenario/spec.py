"""What a scenario file says, checked: `Scenario` and its parts.

A `Scenario` is built by `seapot.scenario.load_scenario`; everything in it has been validated
against the worlds it describes. It makes the source and target environments (fresh copies of
the validated worlds each time). It is frozen: a run in a worker process rebuilds it from its
tables, so a field changed in one process would silently differ in another. Running it (seeds,
source knowledge, agents, scripted events, jobs) is `seapot.run`'s, which this package never
imports.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from voxelhome.world import Heading, World

# Per-method outcome measures an [expect] bound can name (see docs/scenarios.md).
METRICS: dict[str, str] = {
    "success_rate": "fraction of episodes that reached the goal (all runs)",
    "mean_reward": "mean episode reward (all episodes of all runs)",
    "first_reward": "mean over runs of the first episode's reward",
    "final_reward": "mean reward of the last 10 episodes of each run (all, if fewer), mean over runs",
    "jump_start": "first_reward minus that of no transfer (rmax) on the same target",
    "changes_detected": "change signals per run (mean over runs; active exploration not counted)",
    "exploration_steps": "steps spent exploring sub-spaces per run (mean over runs)",
    "mean_steps": "mean steps per episode",
}


@dataclass(frozen=True)
class Edit:
    """One block edit of a world: add `block` at (x, y) (feet level), or clear (x, y)."""

    action: str  # "add" or "remove"
    x: int
    y: int
    block: str
    key: str  # where the file says it, e.g. "target.add[1]"

    def describe(self) -> str:
        if self.action == "add":
            return f"add {self.block} at ({self.x}, {self.y})"
        return f"remove the block at ({self.x}, {self.y})"


@dataclass(frozen=True)
class Difference:
    """How the source or the target world differs from the base world: removals, then additions."""

    edits: tuple[Edit, ...] = ()
    learn_episodes: int | None = None  # [source] only: learn it with R-MAX instead of exactly

    def apply(self, world: World) -> World:
        for e in self.edits:
            if e.action == "remove":
                world.remove(e.x, e.y)
            else:
                world.place(e.x, e.y, e.block)
        return world


@dataclass(frozen=True)
class ScriptedEvent:
    """A scripted change at (episode, step): add or remove blocks, or move the task's item.

    `step` k means after k actions of that episode, before the next; step 0 is before the
    episode starts (its start pose then already sees the change).
    """

    index: int
    episode: int
    step: int
    action: str  # "add", "remove" or "move_item"
    cells: tuple[tuple[int, int], ...] = ()
    block: str = "obstacle"
    place: str | None = None  # move_item: the landmark the item goes to
    note: str = ""

    @property
    def key(self) -> str:
        return f"events[{self.index}]"

    @property
    def when(self) -> tuple[int, int]:
        return self.episode, self.step

    def describe(self) -> str:
        cells = ", ".join(f"({x}, {y})" for x, y in self.cells)
        what = {"add": f"add {self.block} at {cells}", "remove": f"remove the blocks at {cells}",
                "move_item": f"move the item to {self.place}"}[self.action]
        note = f" ({self.note})" if self.note else ""
        return f"{self.key} at episode {self.episode}, step {self.step}: {what}{note}"


@dataclass(frozen=True)
class RunSettings:
    """How much to run: `runs` repetitions of `episodes` episodes per method."""

    runs: int = 1
    episodes: int = 10
    compare: tuple[str, ...] = ()
    compare_episodes: int | None = None  # episodes of the compared methods (default: episodes)
    learn_episodes: int | None = None  # R-MAX source episodes ([source] learn_episodes; capped for --quick)
    events: bool = True  # write events.jsonl ([run] events)
    events_max_mb: float = 50.0  # stop writing it past this size ([run] events_max_mb)


@dataclass(frozen=True)
class Bound:
    """`<metric>_at_least = value` or `<metric>_at_most = value` for one method."""

    metric: str
    op: str  # "at_least" or "at_most"
    value: float
    key: str

    def holds(self, measured: float) -> bool:
        return measured >= self.value if self.op == "at_least" else measured <= self.value


@dataclass(frozen=True)
class ChangeCheck:
    """A change must be detected at `cell` (within `near` cells, Manhattan) in every run, within
    `within_steps` steps of the run's start or of the time `after_event` was applied."""

    key: str
    cell: tuple[int, int]
    within_steps: int
    near: int = 0
    after_event: int | None = None
    signal: str | None = None  # "bocpd" or "model"; None: any but "active"


@dataclass(frozen=True)
class Expectations:
    """The [expect] checks, for the scenario's method and, by sub-table, for compared ones."""

    bounds: tuple[Bound, ...] = ()
    local_goals_in_frontier: bool = False
    exploration_in_subspace: bool = False
    change_detected: tuple[ChangeCheck, ...] = ()
    per_method: dict[str, tuple[Bound, ...]] = field(default_factory=dict)

    def count(self) -> int:
        return (len(self.bounds) + self.local_goals_in_frontier + self.exploration_in_subspace
                + len(self.change_detected) + sum(len(b) for b in self.per_method.values()))

    def needs_rmax(self) -> bool:
        """Jump start is measured against no transfer, so "rmax" must run too."""
        bounds = list(self.bounds) + [b for bs in self.per_method.values() for b in bs]
        return any(b.metric == "jump_start" for b in bounds)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file.

    Attributes (those the viewer reads first): `name`, `title`, `method`, `params`, `seed`,
    `events`; then `world_source` ("house", "plan" or "malmo"), `task` (the voxelhome task
    dict), `start` (x, y, heading) or None for a random start, `run`, `quick`, `expect`,
    `warnings` (problems that do not stop a run, e.g. an event after the last episode).
    """

    path: Path
    name: str
    title: str
    description: str
    world_source: str
    task: dict[str, Any]
    start: tuple[int, int, int] | None
    env_options: dict[str, Any]
    source: Difference
    target: Difference
    events: tuple[ScriptedEvent, ...]
    method: str
    params: dict[str, Any]
    seed: int
    run: RunSettings
    quick: RunSettings
    expect: Expectations
    base_world: World
    source_world: World
    target_world: World
    warnings: tuple[str, ...] = ()
    tables: dict[str, Any] = field(default_factory=dict, repr=False)  # what the loader read
    base_dir: Path | None = None  # where the tables' relative paths start
    config: Any = None  # `params` as the registry parsed them, at load (replace both or neither)

    # -- environments -------------------------------------------------------------------------
    def env_kwargs(self, world: World) -> dict[str, Any]:
        """Keyword arguments of `VoxelHomeEnv` (`voxelhome/House-v0`) for `world`."""
        return {"house": world, "task": dict(self.task), "start": self.start, **self.env_options}

    def make_env(self):
        """The target env (the world the agent faces at episode 0), with a fresh world copy."""
        return _make(self.env_kwargs(self.target_world.copy()))

    def make_source_env(self):
        """The source env (the world the source task was learned in), with a fresh world copy."""
        return _make(self.env_kwargs(self.source_world.copy()))

    @property
    def n_states(self) -> int:
        """The target task's state count."""
        from voxelhome.tasks import task_state_count

        return task_state_count(self.task, self.target_world)

    def methods(self, quick: bool = False) -> list[tuple[str, int]]:
        """(method, episodes per run) for every method run: the scenario's, then compared ones.

        "rmax" joins for one episode when an expectation needs the jump start and it is not
        compared anyway (only its first episode enters the jump start).
        """
        settings = self.settings(quick)
        compare_eps = settings.compare_episodes or settings.episodes
        out = [(self.method, settings.episodes)]
        for name in settings.compare:
            if name != self.method:
                out.append((name, compare_eps))
        if self.expect.needs_rmax() and all(m != "rmax" for m, _ in out):
            out.append(("rmax", 1 if settings.compare_episodes is None else compare_eps))
        return out

    def settings(self, quick: bool = False) -> RunSettings:
        return self.quick if quick else self.run

    def for_run(self, quick: bool = False) -> Scenario:
        """The scenario as a run of it learns its source: with --quick, the R-MAX source
        episodes are those of [run.quick] (at most 200 by default), in a copy whose tables
        say so (so its jobs and cached source are its own)."""
        learn = self.quick.learn_episodes if quick else self.source.learn_episodes
        if learn == self.source.learn_episodes:
            return self
        tables = copy.deepcopy(self.tables)
        tables.setdefault("source", {})["learn_episodes"] = learn
        return dataclasses.replace(self, source=dataclasses.replace(self.source, learn_episodes=learn),
                                   tables=tables)

    # -- reporting ----------------------------------------------------------------------------
    def summary(self) -> str:
        """One line: what world, task, changes and checks the file holds."""
        w = self.target_world
        task = (f"navigate to {self.task.get('goal') or ', '.join(self.task.get('goals') or [])}"
                if self.task["kind"] == "navigate" else
                f"carry the {self.task.get('item', 'cup')} from {self.task.get('source') or 'any place'} "
                f"to {self.task.get('destination') or 'any place'}")
        start = "random start" if self.start is None else (
            f"start ({self.start[0]}, {self.start[1]}) facing {Heading(self.start[2]).label}")
        changes = len(self.source.edits) + len(self.target.edits)
        return (f"{self.world_source} {w.name!r} {w.width}x{w.depth}, {task}, {start}; "
                f"{changes} source/target edit(s), {len(self.events)} event(s), "
                f"{self.expect.count()} check(s); method {self.method}")

    def describe(self) -> dict[str, Any]:
        """A JSON-ready account of the scenario, for results files."""
        return {
            "name": self.name, "title": self.title, "file": str(self.path), "world": self.world_source,
            "house": self.target_world.name, "task": self.task, "start": list(self.start) if self.start else None,
            "env": self.env_options, "method": self.method, "params": _plain(self.params), "seed": self.seed,
            "source": [e.describe() for e in self.source.edits], "target": [e.describe() for e in self.target.edits],
            "source_learn_episodes": self.source.learn_episodes,
            "events": [e.describe() for e in self.events],
            "run": dataclasses.asdict(self.run), "quick": dataclasses.asdict(self.quick),
        }


def _make(kwargs: dict[str, Any]):
    import gymnasium as gym

    import voxelhome  # noqa: F401  (registers voxelhome/House-v0)

    return gym.make("voxelhome/House-v0", disable_env_checker=True, **kwargs)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
