"""Malmo mission XML import: a mission's arena as a voxelhome World, as Minecraft leaves it.

Why: the SEAPoT paper's experiments ran in Project Malmo (Minecraft). Reading its mission files
lets the same arenas run here, without Minecraft, under voxelhome's discrete movement. Only what
discrete movement needs is kept: the three block levels around the agent's feet.

Axes. Malmo x (east) is voxelhome x; Malmo z (south) is voxelhome y; Malmo y (up) is voxelhome z,
with level 0 the floor under the agent, level 1 its feet and level 2 its head. Malmo yaw 0 faces
south, 90 west, 180 north, 270 east. The horizontal extent is cropped to the blocks that differ
from the world generator's ground at those levels, plus the agent's cell (and `margin` cells of
open ground around it); outside it counts as wall, as everywhere in voxelhome.

What Minecraft does after drawing is done here too: the agent falls from its Placement to the
first block that holds it, and so does every DrawItem. A MazeDecorator is generated from its own
parameters (not Malmo's exact draw) and moves the agent to its start block. The first agent's
mission ends (AgentQuitFromTouchingBlockType, AgentQuitFromReachingPosition, dying in lava) and
their rewards (RewardForTouchingBlockType, RewardForReachingPosition, RewardForMissionEnd,
RewardForSendingCommand) become the terminal cells of `Mission.task()`, the task of
`goal = "mission"`. Everything the importer cannot represent gives one `MalmoImportWarning` per
kind, also kept in `Mission.warnings`; a file that cannot be imported raises one `MalmoError`
line naming it (with the notes collected before the problem). docs/malmo.md has the full list.

Input bounds (docs/security.md; voxelhome.malmo.parse): only a regular file of at most MAX_MISSION_BYTES is
read, its size checked by `fstat` before a byte is read (a FIFO or device is refused at once);
a document type declaration (DTD: entities, attribute defaults) is refused outright, as are
more than MAX_ELEMENTS elements; a number attribute is refused by its length before `int()` or
`float()` sees it.

Layout (docs/malmo.md): this package's __init__ holds the public API and `_load`, which runs
the import top down, one concept per module below it:

    parse       the bounded file read, the DTD refusal, elements by local name
    numbers     xs:int / xs:decimal attributes, refused by length, syntax and world border
    minecraft   the block vocabulary: voxelhome names, solid, holds what falls
    ground      the world generator's layers, open ground past the drawing, unmodelled hazards
    shapes      DrawBlock, DrawCuboid, DrawSphere, DrawLine, clipped analytically
    decorators  DrawingDecorator and MazeDecorator (generated here)
    gravity     the agent's Placement and DrawItems falling to what holds them
    build       the cropped World, its voxels and marker landmarks
    inventory   the start inventory
    ends        mission ends and rewards, the goal landmark

Names that tests or benchmarks used from the single module are re-exported here; MAX_SIDE is
read from this package at each call, so `voxelhome.malmo.MAX_SIDE = n` still raises the limit.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voxelhome.errors import MalmoError
from voxelhome.malmo.build import MARKER_MAX_CELLS, _build_world  # noqa: F401
from voxelhome.malmo.decorators import MAX_MAZE_CELLS, _read_handlers  # noqa: F401
from voxelhome.malmo.ends import _mission_ends
from voxelhome.malmo.ground import DEFAULT_FLAT, _generator_layers, _note_hazards, _reachable  # noqa: F401
from voxelhome.malmo.gravity import _column, _drop_items, _placement, _settle
from voxelhome.malmo.inventory import InventoryItem, _apply_inventory, _inventory
from voxelhome.malmo.minecraft import BLOCK_NAMES, BUILD_HEIGHT, ITEM_NAMES, UNMODELLED_HAZARDS  # noqa: F401
from voxelhome.malmo.numbers import MAX_DECIMAL_CHARS, MAX_INT_CHARS, WORLD_LIMIT  # noqa: F401
from voxelhome.malmo.parse import MAX_ELEMENTS, MAX_MISSION_BYTES, _agent_section, _children, _find, _read_root  # noqa: F401
from voxelhome.malmo.shapes import _Canvas, _Cuboid, _Line, _Sphere, line_points  # noqa: F401
from voxelhome.tasks import MissionEnd
from voxelhome.world import Heading, World


# Largest world (blocks per side, margin included) the importer builds. It was 2048, but loading
# and building VoxelHomeEnv on such a world takes about 9 s and 2.5 GB; at 1024 about 1.5 s and
# 0.7 GB (docs/malmo.md has the measurements).
MAX_SIDE = 1024


class MalmoImportWarning(UserWarning):
    """Part of a mission the importer cannot represent; the import goes on without it."""


@dataclass(frozen=True)
class Mission:
    """An imported mission: the world, the agent's start pose, its ends and what was left out.

    `origin` is the Malmo (x, z) of voxelhome cell (0, 0); `feet_y` is the Malmo y of level 1
    (the floor is `feet_y - 1`, the head `feet_y + 1`), after the agent's fall.
    """

    path: Path
    world: World
    start: tuple[int, int, int]  # (x, y, heading): 0 north, 1 east, 2 south, 3 west
    origin: tuple[int, int]
    feet_y: int
    inventory: tuple[InventoryItem, ...]
    warnings: tuple[str, ...]
    summary: str  # the mission's About/Summary text
    ends: tuple[MissionEnd, ...] = ()
    step_reward: float = 0.0  # RewardForSendingCommand's reward, 0 without one (as in Malmo)
    goal: str | None = None  # the landmark of the mission's best end
    held: tuple[str, ...] = ()  # voxelhome items of the start inventory

    def to_malmo(self, x: int, y: int) -> tuple[int, int]:
        """The Malmo block (x, z) of voxelhome cell (x, y)."""
        return x + self.origin[0], y + self.origin[1]

    def from_malmo(self, x: float, z: float) -> tuple[int, int]:
        """The voxelhome cell (x, y) holding Malmo position (x, z) (maybe outside the world)."""
        return math.floor(x) - self.origin[0], math.floor(z) - self.origin[1]

    def task(self) -> dict:
        """The mission's own task as a voxelhome task dict: navigate to `goal`, end where it ends.

        Raises:
            MalmoError: the mission has no end with a positive reward that voxelhome can reach.
        """
        if self.goal is None:
            ends = ", ".join(f"{e.name} ({e.reward:g})" for e in self.ends) or "none"
            raise MalmoError(
                f"{self.path}: the mission has no goal voxelhome can model (no walkable cell ends it with a "
                f"positive reward; ends: {ends}); give a task of your own"
            )
        return {"kind": "navigate", "goal": self.goal, "step_reward": self.step_reward,
                "ends": [e.as_dict() for e in self.ends]}

    def describe(self) -> str:
        """One line: size, start, landmarks, number of warnings."""
        x, y, h = self.start
        heading = Heading(h).label
        marks = ", ".join(f"{n} {c}" for n, c in self.world.landmarks.items())
        return (
            f"{self.path.name}: {self.world.width} x {self.world.depth} cells, start ({x}, {y}) facing "
            f"{heading}, landmarks: {marks}; {len(self.warnings)} warning(s)"
        )


def load_mission(path: str | Path, margin: int = 0) -> Mission:
    """Read a Malmo mission file into a voxelhome World with the agent's start pose.

    Args:
        path: the mission XML.
        margin: cells of the generator's ground kept around the drawing (open ground where the
            floor continues past it; 0 makes everything outside the drawing wall).

    Raises:
        MalmoError: one line: missing file, not XML, not a <Mission>, nothing drawn, no fixed
            Placement, a bad attribute, a start inside a block, or a world too large.
    """
    if isinstance(margin, bool) or not isinstance(margin, (int, np.integer)) or not 0 <= margin <= MAX_SIDE:
        raise MalmoError(f"margin must be a whole number of cells 0..{MAX_SIDE}, got {margin!r}")
    path, root = _read_root(path)
    notes: list[str] = []
    try:
        mission = _load(path, root, int(margin), notes)
    except MalmoError as exc:
        if notes:  # what the importer already knew is part of the answer
            raise MalmoError(f"{exc} (noted before: {'; '.join(dict.fromkeys(notes))})") from None
        raise
    for message in mission.warnings:
        warnings.warn(message, MalmoImportWarning, stacklevel=2)
    return mission


def read_inventory(path: str | Path) -> tuple[InventoryItem, ...]:
    """The first agent's start inventory; works on missions without a DrawingDecorator too."""
    path, root = _read_root(path)
    return _inventory(_agent_section(root, path), path)


def _load(path: Path, root: ET.Element, margin: int, notes: list[str]) -> Mission:
    handlers = _find(root, "ServerSection", "ServerHandlers")
    agent = _agent_section(root, path)
    if len(_children(root, "AgentSection")) > 1:
        notes.append(f"{len(_children(root, 'AgentSection'))} agents; only the first is imported")
    layers = _generator_layers(handlers, notes)
    shapes, items, maze = _read_handlers(path, root, handlers, notes)
    if maze is None:
        x, y, z, heading = _placement(agent, path, notes)
    else:  # MazeDecorator overwrites the Placement, keeping its yaw
        x, y, z = maze.start
        heading = _placement(agent, path, notes)[3] if _find(agent, "AgentStart", "Placement") is not None else 2
    cx, cz = math.floor(x), math.floor(z)
    feet = _settle(path, _column(layers, shapes, cx, cz), cx, math.floor(y), cz, notes)
    items = _drop_items(items, layers, shapes, feet, notes)
    built = _build_world(path, layers, shapes, items, (cx, feet, cz), margin, notes, MAX_SIDE)
    world, origin, codes, palette = built
    start = (cx - origin[0], cz - origin[1], heading)
    world.landmarks = {"start": start[:2], **world.landmarks}
    inventory = _inventory(agent, path)
    held = _apply_inventory(inventory, notes)
    ends, step_reward, goal = _mission_ends(path, agent, maze, world, codes, palette, origin, feet, start, notes)
    _note_hazards(world, start[:2], notes)
    messages = tuple(f"{path.name}: {n}" for n in dict.fromkeys(notes))
    summary = _find(root, "About", "Summary")
    text = (summary.text or "").strip() if summary is not None else ""
    return Mission(path, world, start, origin, feet, inventory, messages, text, ends, step_reward, goal, held)


__all__ = [
    "BLOCK_NAMES",
    "ITEM_NAMES",
    "MAX_SIDE",
    "InventoryItem",
    "MalmoImportWarning",
    "Mission",
    "MissionEnd",
    "line_points",
    "load_mission",
    "read_inventory",
]
