"""The visitor's edits, kept: recorded with when they were made, carried into every restart,
undone, cleared, saved as a scenario `seapot run` reproduces, and a run exported.

Split out of `web.edits` (which decides whether a click may edit the house) so that what
happens to edits once made is one object. The `EditKeeper` owns the list of edits in force
(`edits`, oldest first) and is given the app. Files go only into the keeper's own folder
(`save_dir`, chosen by whoever started the server), under names it makes itself: nothing a page
sends reaches a path. They are written whole or not at all (`seapot.files.atomic_write`).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

from seapot.files import atomic_write
from voxelhome.blocks import BLOCKS
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET
from web.methods import method_params
from web.tomlout import dumps

DEFAULT_SAVE_DIR = "viewer-saves"  # relative to where `seapot serve` runs
MAX_FILES = 200  # files one server writes at most (pages could ask for one a tenth of a second)


@dataclass(frozen=True)
class UserEdit:
    """One edit a visitor made: "place" `block` at (x, y), or "remove" what stood there
    (`removed`: (z, block name) per voxel cleared, so that it can be undone); `episode` and
    `step` say when, as a scenario's `[[events]]` count them."""

    kind: str
    x: int
    y: int
    block: str = "obstacle"
    episode: int = 0
    step: int = 0
    removed: tuple[tuple[int, str], ...] = ()

    def event(self) -> dict:
        """This edit as a scenario's `[[events]]` table."""
        table = {"episode": self.episode, "step": self.step}
        if self.kind == "place":
            table["add"] = [[self.x, self.y, self.block]]
        else:
            table["remove"] = [[self.x, self.y]]
        table["note"] = "made in the viewer"
        return table


def when(driver) -> tuple[int, int]:
    """(episode, step) an edit made now falls at, as `[[events]]` count them: between episodes
    (the last one ended) it is step 0 of the next one."""
    if driver is None:
        return 0, 0
    return (driver.episode + 1, 0) if driver.done else (max(driver.episode, 0), driver.t)


def safe_stem(text: str) -> str:
    """A file name's stem from a scenario's name: lower-case letters, digits and dashes only."""
    stem = re.sub(r"[^a-z0-9]+", "-", Path(str(text)).stem.lower()).strip("-")
    return stem[:40] or "scenario"


class EditKeeper:
    """The edits in force on `app`'s house, and the files made from them."""

    def __init__(self, app, save_dir: str | Path = DEFAULT_SAVE_DIR) -> None:
        self.app = app
        self.save_dir = Path(save_dir)
        self.edits: list[UserEdit] = []
        self._serial = itertools.count(1)

    # -- recording ---------------------------------------------------------------------------
    def placed(self, x: int, y: int, block: int | str) -> None:
        name = BLOCKS[block].name if isinstance(block, int) else str(block)
        self.edits.append(UserEdit("place", x, y, name, *when(self.app.driver)))

    def removed(self, x: int, y: int, world_edits) -> None:
        cleared = tuple((int(e.z), BLOCKS[e.previous].name) for e in world_edits)
        self.edits.append(UserEdit("remove", x, y, episode=when(self.app.driver)[0],
                                   step=when(self.app.driver)[1], removed=cleared))

    # -- undo --------------------------------------------------------------------------------
    def undo(self) -> str:
        """Take back the last edit in force; returns what happened."""
        app = self.app
        with app.run_lock:
            if not self.edits:
                return "nothing to undo"
            edit = self.edits[-1]
            world = app.env.unwrapped.world
            with world.lock:
                try:
                    if edit.kind == "place":
                        world.remove(edit.x, edit.y, FEET)
                        if app.ghost is not None:
                            app.ghost.queue_edit("remove", edit.x, edit.y)
                    else:
                        for z, block in edit.removed:
                            world.place(edit.x, edit.y, block, z)
                            if app.ghost is not None and z == FEET:
                                app.ghost.queue_edit("place", edit.x, edit.y, block)
                except WorldEditError as exc:
                    return f"cannot undo the {edit.kind} at ({edit.x}, {edit.y}): {exc}"
            self.edits.pop()
            app.change_undone(edit.x, edit.y)
        return f"undid: {edit.kind} at ({edit.x}, {edit.y})"

    def clear(self) -> str:
        """Take back every edit in force, newest first; returns what happened."""
        n = 0
        with self.app.run_lock:
            while self.edits:
                text = self.undo()
                if not text.startswith("undid"):
                    return f"cleared {n} of your edits; then {text}"
                n += 1
        return f"cleared your {n} edits: the house is as the scenario builds it" if n else "you have made no edits"

    # -- restarts ----------------------------------------------------------------------------
    def carry(self, env, ghost, same_house: bool) -> str:
        """Make the edits in force again in a new run's `env` (and `ghost`), from its start:
        each is now at episode 0, step 0. Returns what to tell the visitor ('' when nothing)."""
        if not self.edits:
            return ""
        if not same_house:
            n, self.edits = len(self.edits), []
            return f"your {n} edits were for the other house; this one starts as built"
        world, kept, lost = env.unwrapped.world, [], []
        with world.lock:
            for edit in self.edits:
                try:
                    if edit.kind == "place":
                        world.place(edit.x, edit.y, edit.block, FEET)
                    else:
                        world.remove(edit.x, edit.y)
                except WorldEditError as exc:
                    lost.append(f"({edit.x}, {edit.y}): {exc}")
                    continue
                kept.append(dataclasses.replace(edit, episode=0, step=0))
                if ghost is not None:
                    ghost.queue_edit(edit.kind, edit.x, edit.y, edit.block if edit.kind == "place" else None)
        self.edits = kept
        text = f"kept your {len(kept)} edit{'s' * (len(kept) != 1)} in the new run"
        return text + (f"; dropped {'; '.join(lost)}" if lost else "")

    # -- files -------------------------------------------------------------------------------
    def scenario_tables(self) -> dict:
        """The current scenario's tables with the edits in force as `[[events]]`, the method
        and parameters running, and enough episodes to reach the last edit."""
        app = self.app
        sc = app.scenario.file
        tables = copy.deepcopy(sc.tables)
        world = tables.get("world", {})
        if "malmo" in world and sc.base_dir is not None:  # relative to the file it came from
            world["malmo"] = str((Path(sc.base_dir) / world["malmo"]).resolve())
        tables["name"] = safe_stem(tables.get("name") or sc.name) + "-edited"
        tables["title"] = f"{sc.title or sc.name} (with {len(self.edits)} edits made in the viewer)"
        tables["events"] = list(tables.get("events", [])) + [e.event() for e in self.edits]
        tables["agent"] = {"method": app.method, **{k: v for k, v in method_params(app.method, app.params).items()
                                                   if isinstance(v, (int, float, str, bool))}}
        last = max([e.episode for e in self.edits] + [ev.get("episode", 0) for ev in tables["events"]] + [0])
        run = {k: v for k, v in tables.get("run", {}).items() if k not in ("quick", "compare", "compare_episodes")}
        run["runs"] = 1
        run["episodes"] = max(int(run.get("episodes", 1)), last + 2)
        tables["run"] = run
        tables.pop("expect", None)  # what the file expected need not hold with the edits
        return tables

    def save_scenario(self) -> tuple[Path, str]:
        """Write the scenario with the edits into `save_dir`; returns (path, the file's text)."""
        with self.app.run_lock:
            text = ("# Saved by `seapot serve`: the scenario as it ran, with the edits made in the viewer\n"
                    "# as [[events]] at the episode and step each was made. `seapot run` this file.\n\n"
                    + dumps(self.scenario_tables()))
        return self._write("toml", text), text

    def export_run(self) -> tuple[Path, str]:
        """Write the run so far (rewards per episode, the recent events, the edits) as JSON."""
        app = self.app
        with app.run_lock:
            events = [{"kind": e.kind, **_plain(dataclasses.asdict(e))} for e in list(app.record.events)]
            data = {"scenario": app.scenario.name, "title": app.scenario.title, "method": app.method,
                    "params": _plain(app.params), "episode_rewards": list(app.stats.episode_rewards),
                    "episode": app.stats.episode, "step": app.stats.step,
                    "edits": [dataclasses.asdict(e) for e in self.edits], "events": events}
        text = json.dumps(data, indent=1)
        return self._write("json", text), text

    def _write(self, suffix: str, text: str) -> Path:
        serial = next(self._serial)
        if serial > MAX_FILES:
            raise ValueError(f"this viewer has written its {MAX_FILES} files; restart seapot serve to write more")
        self.save_dir.mkdir(parents=True, exist_ok=True)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        kind = "scenario" if suffix == "toml" else "run"
        path = self.save_dir / f"{safe_stem(self.app.scenario.name)}-{kind}-{stamp}-{serial}.{suffix}"
        atomic_write(path, text)
        return path


def _plain(value):
    """`value` with numpy numbers and tuples made JSON's own."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return value.tolist()
    return value if isinstance(value, (int, float, str, bool, type(None))) else str(value)
