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

Input bounds (docs/security.md): only a regular file of at most MAX_MISSION_BYTES is
read, its size checked by `fstat` before a byte is read (a FIFO or device is refused at once);
a document type declaration (DTD: entities, attribute defaults) is refused outright, as are
more than MAX_ELEMENTS elements; a number attribute is refused by its length before `int()` or
`float()` sees it.
"""

from __future__ import annotations

import math
import os
import re
import stat
import warnings
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from voxelhome.blocks import AIR, BY_NAME
from voxelhome.errors import MalmoError
from voxelhome.tasks import MissionEnd
from voxelhome.world import FEET, HEADING_DX, HEADING_DY, Heading, World

# Malmo block name -> voxelhome block name, where voxelhome has the block or a close stand-in.
_SAME = (
    "air bed bookshelf carpet chest cobblestone diamond_block dirt emerald_block glass gold_block "
    "grass lapis_block lava log planks sandstone stone water"
).split()
BLOCK_NAMES: dict[str, str] = {name: name for name in _SAME} | {
    "stained_glass": "glass",
    "glass_pane": "glass",
    "stained_glass_pane": "glass",
    "flowing_lava": "lava",
    "flowing_water": "water",
    "log2": "log",
    "mossy_cobblestone": "cobblestone",
    "red_sandstone": "sandstone",
    "stonebrick": "stone",
    "trapped_chest": "chest",
}
# Malmo blocks an agent walks into or through (everything else is a solid cube).
_FLUIDS = {"air", "water", "flowing_water", "lava", "flowing_lava", "carpet"}
# Passable Malmo blocks voxelhome has no type for: imported as air.
_PASSABLE = set(
    "torch redstone_torch unlit_redstone_torch red_flower yellow_flower tallgrass double_plant sapling "
    "deadbush reeds wheat carrots potatoes brown_mushroom red_mushroom rail golden_rail detector_rail "
    "activator_rail ladder vine snow_layer redstone_wire lever stone_button wooden_button web fire "
    "stone_pressure_plate wooden_pressure_plate light_weighted_pressure_plate tripwire tripwire_hook "
    "heavy_weighted_pressure_plate standing_sign wall_sign waterlily".split()
)
ITEM_NAMES: dict[str, str] = {"diamond": "diamond", "apple": "apple", "book": "book"}
UNMODELLED_HAZARDS = ("water",)  # walkable here; lava is modelled (blocks.HAZARDS)
_DEADLY = ("lava", "flowing_lava")  # touching them kills the agent, which ends a Malmo mission

# Numeric block ids in FlatWorldGenerator strings (Minecraft 1.8-1.12).
_FLAT_IDS = {
    0: "air", 1: "stone", 2: "grass", 3: "dirt", 4: "cobblestone", 5: "planks", 7: "bedrock",
    8: "flowing_water", 9: "water", 10: "flowing_lava", 11: "lava", 12: "sand", 13: "gravel",
    17: "log", 20: "glass", 22: "lapis_block", 24: "sandstone", 41: "gold_block", 49: "obsidian",
    57: "diamond_block", 79: "ice", 80: "snow", 82: "clay", 87: "netherrack", 98: "stonebrick",
    133: "emerald_block", 152: "redstone_block", 159: "stained_hardened_clay", 172: "hardened_clay",
}
DEFAULT_FLAT = "3;7,2*3,2;1;village"  # Malmo's default generatorString
# Largest world (blocks per side, margin included) the importer builds. It was 2048, but loading
# and building VoxelHomeEnv on such a world takes about 9 s and 2.5 GB; at 1024 about 1.5 s and
# 0.7 GB (docs/malmo.md has the measurements).
MAX_SIDE = 1024
WORLD_LIMIT = 30_000_000  # Minecraft's world border is at +-29,999,984; coordinates beyond are refused
BUILD_HEIGHT = 256  # blocks exist at y 0..255 (Minecraft 1.11, Malmo's version)
MAX_MAZE_CELLS = 10_000  # cells of a MazeDecorator the importer generates
MARKER_MAX_CELLS = 3  # a block type drawn on at most this many cells marks a place: a landmark
_HEADING_OF_YAW = (2, 3, 0, 1)  # yaw 0, 90, 180, 270 -> south, west, north, east
_MAX_REWARD = 1e15  # a reward's magnitude (xs:decimal has no bound; float sums must stay exact enough)
MAX_MISSION_BYTES = 2_000_000  # Malmo's sample missions are at most 25 kB
MAX_ELEMENTS = 20_000  # XML elements of a mission (the samples have at most 433)
MAX_INT_CHARS = 12  # an xs:int attribute (Minecraft's world is 9 digits wide) is refused beyond this
MAX_DECIMAL_CHARS = 24  # an xs:decimal attribute, sign, point and fraction included
_XS_INT = re.compile(r"\s*[+-]?[0-9]+\s*")
_XS_DECIMAL = re.compile(r"\s*[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)\s*")


class MalmoImportWarning(UserWarning):
    """Part of a mission the importer cannot represent; the import goes on without it."""


class InventoryItem(NamedTuple):
    """One `InventoryObject` of the agent's start inventory (Malmo names, not mapped)."""

    slot: int
    type: str
    quantity: int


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
    built = _build_world(path, layers, shapes, items, (cx, feet, cz), margin, notes)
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


# -- XML ---------------------------------------------------------------------------------------
def _local(tag: object) -> str:
    """An element's tag without its namespace (comments and the like give '')."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _children(el: ET.Element | None, name: str) -> list[ET.Element]:
    return [] if el is None else [c for c in el if _local(c.tag) == name]


def _find(el: ET.Element | None, *names: str) -> ET.Element | None:
    """The first element down the path of local names, or None."""
    for name in names:
        found = _children(el, name)
        if not found:
            return None
        el = found[0]
    return el


def _read_root(path: str | Path) -> tuple[Path, ET.Element]:
    path = Path(path)
    data = _read_bounded(path)
    _refuse_dtd(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise MalmoError(f"{path}: not a readable XML file ({exc})") from None
    if _local(root.tag) != "Mission":
        raise MalmoError(f"{path}: the root element is <{_local(root.tag)}>, not a Malmo <Mission>")
    return path, root


def _read_bounded(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_MISSION_BYTES, its size checked before reading.

    Opened without blocking, so a FIFO is refused at once, as are devices and directories
    (by `fstat` on the open descriptor); at most MAX_MISSION_BYTES + 1 bytes are read."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise MalmoError(f"{path}: no such Malmo mission file") from None
    except (OSError, ValueError) as exc:
        raise MalmoError(f"{path}: cannot open the Malmo mission file ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode)
                    else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a special file")
            raise MalmoError(f"{path}: is {kind}, not a regular file; a Malmo mission is an XML file")
        if st.st_size > MAX_MISSION_BYTES:
            raise MalmoError(f"{path}: is {st.st_size:,} bytes; Malmo mission files are at most {MAX_MISSION_BYTES:,}")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= MAX_MISSION_BYTES:
            chunk = os.read(fd, MAX_MISSION_BYTES + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise MalmoError(f"{path}: cannot read the Malmo mission file ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if total > MAX_MISSION_BYTES:
        raise MalmoError(f"{path}: grew past {MAX_MISSION_BYTES:,} bytes while read; Malmo mission files are at most "
                         f"{MAX_MISSION_BYTES:,}")
    return b"".join(chunks)


class _Refused(Exception):
    pass


def _refuse_dtd(path: Path, data: bytes) -> None:
    """Refuse a document type declaration (so any DTD: entities, ATTLIST defaults) and more than
    MAX_ELEMENTS elements, in one pass of expat before the tree is built.

    A DTD can change what the file says without it being visible where it is used: an ATTLIST
    default turns every DrawCuboid without a type into lava, an entity expands to anything.
    Malmo's own missions have none (they are validated against Mission.xsd, not a DTD)."""
    parser = expat.ParserCreate()
    count = [0]

    def doctype(name, *_):
        raise _Refused(f"has a document type declaration (<!DOCTYPE {str(name)[:40]} ...>); Malmo missions need none "
                       "and the importer refuses DTDs, entities and attribute defaults")

    def entity(name, *_):
        raise _Refused(f"declares an entity ({str(name)[:40]!r}); the importer refuses DTDs and entities")

    def element(*_):
        count[0] += 1
        if count[0] > MAX_ELEMENTS:
            raise _Refused(f"has more than {MAX_ELEMENTS:,} XML elements; the importer reads at most that many")

    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    parser.UnparsedEntityDeclHandler = entity
    parser.StartElementHandler = element
    try:
        parser.Parse(data, True)
    except _Refused as exc:
        raise MalmoError(f"{path}: {exc}") from None
    except expat.ExpatError as exc:
        raise MalmoError(f"{path}: not a readable XML file ({exc})") from None


def _no_drawing_message(path: Path, root: ET.Element) -> str:
    others = sorted({_local(e.tag) for e in root.iter() if _local(e.tag).endswith("Decorator")})
    uses = f" (it uses {', '.join(others)}, which the importer does not read)" if others else ""
    return (
        f"{path}: no DrawingDecorator or MazeDecorator in ServerSection/ServerHandlers, so the mission "
        f"draws no arena to import{uses}; the importer needs a DrawingDecorator"
    )


def _agent_section(root: ET.Element, path: Path) -> ET.Element:
    agents = _children(root, "AgentSection")
    if not agents:
        raise MalmoError(f"{path}: no <AgentSection>; a Malmo mission needs one per agent")
    return agents[0]


def _number(el: ET.Element | dict, name: str, where: str, default: float | None = None,
            limit: float = WORLD_LIMIT) -> float:
    """An xs:decimal attribute: digits and a point only (no exponent, NaN or infinity), |value| <= limit."""
    raw = el.get(name)
    if raw is None:
        if default is None:
            raise MalmoError(f"{where} has no {name!r} attribute")
        return default
    if len(raw.strip()) > MAX_DECIMAL_CHARS:
        raise MalmoError(f"{where}: {name}={raw.strip()[:16]!r}... has {len(raw.strip()):,} characters; a number "
                         f"here has at most {MAX_DECIMAL_CHARS} (and lies inside Minecraft's world)")
    if not _XS_DECIMAL.fullmatch(raw):
        raise MalmoError(f"{where}: {name}={raw!r} is not a number (xs:decimal: digits and a point)")
    value = float(raw)
    if not math.isfinite(value) or abs(value) > limit:
        if limit == WORLD_LIMIT:
            raise MalmoError(f"{where}: {name}={raw!r} is outside Minecraft's world (at most {WORLD_LIMIT:,})")
        raise MalmoError(f"{where}: {name}={raw!r} is too large (at most {limit:g})")
    return value


def _int(el: ET.Element, name: str, where: str, default: int | None = None) -> int:
    """An xs:int attribute, also bounded by Minecraft's world border (WORLD_LIMIT)."""
    raw = el.get(name)
    if raw is None:
        if default is None:
            raise MalmoError(f"{where} has no {name!r} attribute")
        return default
    if len(raw.strip()) > MAX_INT_CHARS:
        raise MalmoError(f"{where}: {name}={raw.strip()[:16]!r}... has {len(raw.strip()):,} characters; an integer "
                         f"here has at most {MAX_INT_CHARS} (and lies inside Minecraft's world)")
    if not _XS_INT.fullmatch(raw):
        raise MalmoError(f"{where}: {name}={raw!r} is not an integer (xs:int: digits only)")
    value = int(raw)
    if abs(value) > WORLD_LIMIT:
        raise MalmoError(f"{where}: {name}={raw!r} is outside Minecraft's world (at most {WORLD_LIMIT:,})")
    return value


def _type(el: ET.Element, where: str, attr: str = "type") -> str:
    value = (el.get(attr) or "").strip()
    if not value:
        raise MalmoError(f"{where} has no {attr!r} attribute")
    return value.removeprefix("minecraft:")


def _types(el: ET.Element, where: str) -> list[str]:
    """A BlockList attribute: block types separated by spaces."""
    return [t.removeprefix("minecraft:") for t in _type(el, where).split()]


# -- agent ---------------------------------------------------------------------------------------
def _placement(agent: ET.Element, path: Path, notes: list[str]) -> tuple[float, float, float, int]:
    """Malmo position (x, y, z) of the agent and its voxelhome heading."""
    placement = _find(agent, "AgentStart", "Placement")
    if placement is None:
        raise MalmoError(
            f"{path}: no AgentSection/AgentStart/Placement; Malmo would spawn the agent at a random "
            f"point, and the importer needs a fixed start"
        )
    where = f"{path}: <Placement>"
    x, y, z = (_number(placement, a, where) for a in "xyz")
    yaw = _number(placement, "yaw", where, 0.0)
    quarter = math.floor(yaw / 90.0 + 0.5)
    if abs(yaw - 90.0 * quarter) > 1e-6:
        notes.append(f"yaw {yaw:g} rounded to {90 * (quarter % 4)} (discrete headings only)")
    return x, y, z, _HEADING_OF_YAW[quarter % 4]


def _settle(path: Path, column: list[str], x: int, feet: int, z: int, notes: list[str]) -> int:
    """The agent's feet y after it falls, as in Minecraft, to the first block that holds it."""
    where = f"{path}: the agent starts"

    def at(y: int) -> str:
        return column[y] if 0 <= y < BUILD_HEIGHT else "air"

    if _solid(at(feet)):
        raise MalmoError(f"{where} with its feet inside a solid block ({at(feet)}) at Malmo ({x}, {feet}, {z})")
    landed = min(feet, BUILD_HEIGHT)
    while landed > 0 and not _holds(at(landed - 1)):
        landed -= 1
    if landed <= 0:  # nothing below it, or a Placement under the world
        raise MalmoError(f"{where} at Malmo ({x}, {feet}, {z}) above no block at all: it would fall out of the world")
    if _solid(at(landed + 1)):
        raise MalmoError(
            f"{where} at Malmo ({x}, {feet}, {z}) and stands at y={landed} with its head inside a solid block "
            f"({at(landed + 1)}) at Malmo ({x}, {landed + 1}, {z})"
        )
    if landed != feet:
        notes.append(f"the agent is placed {feet - landed} block(s) above the floor; dropped to y={landed}")
    return landed


def _solid(name: str) -> bool:
    """Blocks the agent's body (a full cube as far as movement goes)."""
    return name not in _FLUIDS and name not in _PASSABLE


def _holds(name: str) -> bool:
    """Something falling stops on it (carpets and fluids too, as voxelhome walks on them)."""
    return name != "air" and name not in _PASSABLE


def _inventory(agent: ET.Element, path: Path) -> tuple[InventoryItem, ...]:
    inventory = _find(agent, "AgentStart", "Inventory")
    if inventory is None:
        return ()
    items = []
    for i, obj in enumerate(inventory, 1):
        if _local(obj.tag) in ("InventoryObject", "InventoryItem", "InventoryBlock"):
            where = f"{path}: <{_local(obj.tag)}> #{i} of Inventory"
            items.append(InventoryItem(_int(obj, "slot", where), _type(obj, where), _int(obj, "quantity", where, 1)))
    return tuple(items)


def _apply_inventory(inventory: tuple[InventoryItem, ...], notes: list[str]) -> tuple[str, ...]:
    """The voxelhome items of the start inventory; one note on what cannot be carried."""
    held = tuple(dict.fromkeys(ITEM_NAMES[i.type] for i in inventory if i.type in ITEM_NAMES))
    rest = sorted({i.type for i in inventory if i.type not in ITEM_NAMES})
    if rest:
        notes.append(
            f"start inventory not applied: voxelhome has no {', '.join(rest)} (its agent carries only a "
            f"pick-and-place task's item" + (f"; {', '.join(held)} is held when the task carries it)" if held else ")")
        )
    return held


# -- world generator -------------------------------------------------------------------------------
def _generator_layers(handlers: ET.Element | None, notes: list[str]) -> list[str]:
    """The Malmo block at each y (bottom up) before anything is drawn; above them, air."""
    flat = _children(handlers, "FlatWorldGenerator")
    if not flat:
        found = sorted({_local(e.tag) for e in (handlers if handlers is not None else []) if _local(e.tag).endswith("Generator")})
        notes.append(f"{', '.join(found) or 'no world generator'}: not modelled; undrawn space is air")
        return []
    spec = flat[0].get("generatorString") or DEFAULT_FLAT
    try:
        return _flat_layers(spec)[:BUILD_HEIGHT]
    except ValueError:
        notes.append(f"cannot read FlatWorldGenerator generatorString {spec[:80]!r}; undrawn space is air")
        return []


def _flat_layers(spec: str) -> list[str]:
    """Block names bottom-up from a superflat preset such as '3;7,220*1,5*3,2;3;'."""
    parts = spec.split(";")
    if len(parts) < 2:
        raise ValueError(spec)
    layers: list[str] = []
    for token in parts[1].split(","):
        match = re.fullmatch(r"\s*(?:(\d{1,4})[*x])?\s*(?:minecraft:)?([a-z_]+|\d{1,4})(?::\d+)?\s*", token)
        if match is None:
            raise ValueError(token)
        count, block = int(match.group(1) or 1), match.group(2)
        name = _FLAT_IDS.get(int(block), f"block#{block}") if block.isdigit() else block
        layers += [name] * min(count, BUILD_HEIGHT)
        if len(layers) >= BUILD_HEIGHT:
            break
    return layers


# -- drawing ---------------------------------------------------------------------------------------
# Each shape is clipped analytically: `bounds` gives its plan extent at some levels without
# listing a voxel, `paint` fills only the part inside the canvas, `paint_column` one column.
@dataclass
class _Canvas:
    """The Malmo blocks at the agent's three levels over the world's extent (Malmo coords)."""

    codes: np.ndarray  # int32 (w, d, 3)
    x0: int
    z0: int
    y0: int

    @property
    def x1(self) -> int:
        return self.x0 + self.codes.shape[0] - 1

    @property
    def z1(self) -> int:
        return self.z0 + self.codes.shape[1] - 1

    @property
    def y1(self) -> int:
        return min(self.y0 + 2, BUILD_HEIGHT - 1)


@dataclass
class _Cuboid:
    type: str
    lo: tuple[int, int, int]  # x, y, z, inclusive
    hi: tuple[int, int, int]

    def bounds(self, ylo: int, yhi: int) -> tuple[int, int, int, int] | None:
        if self.hi[1] < ylo or self.lo[1] > yhi:
            return None
        return self.lo[0], self.hi[0], self.lo[2], self.hi[2]

    def paint(self, canvas: _Canvas, codes: dict[str, int]) -> None:
        xa, xb = max(self.lo[0], canvas.x0), min(self.hi[0], canvas.x1)
        za, zb = max(self.lo[2], canvas.z0), min(self.hi[2], canvas.z1)
        ya, yb = max(self.lo[1], canvas.y0), min(self.hi[1], canvas.y1)
        if xa <= xb and za <= zb and ya <= yb:
            canvas.codes[xa - canvas.x0 : xb - canvas.x0 + 1, za - canvas.z0 : zb - canvas.z0 + 1,
                         ya - canvas.y0 : yb - canvas.y0 + 1] = codes[self.type]

    def paint_column(self, column: list[str], x: int, z: int) -> None:
        if self.lo[0] <= x <= self.hi[0] and self.lo[2] <= z <= self.hi[2]:
            ya, yb = max(self.lo[1], 0), min(self.hi[1], BUILD_HEIGHT - 1)
            if ya <= yb:
                column[ya : yb + 1] = [self.type] * (yb - ya + 1)

    def types(self) -> tuple[str, ...]:
        return (self.type,)


@dataclass
class _Sphere:
    """Malmo's DrawSphere: the blocks with (dx^2 + dy^2 + dz^2) <= radius^2."""

    type: str
    centre: tuple[int, int, int]
    radius: int

    def bounds(self, ylo: int, yhi: int) -> tuple[int, int, int, int] | None:
        cx, cy, cz = self.centre
        dy = 0 if ylo <= cy <= yhi else min(abs(ylo - cy), abs(yhi - cy))
        if self.radius < 0 or dy > self.radius:
            return None
        h = math.isqrt(self.radius**2 - dy * dy)
        return cx - h, cx + h, cz - h, cz + h

    def paint(self, canvas: _Canvas, codes: dict[str, int]) -> None:
        cx, cy, cz = self.centre
        for y in range(canvas.y0, canvas.y1 + 1):
            rr = self.radius**2 - (y - cy) ** 2
            if self.radius < 0 or rr < 0:
                continue
            h = math.isqrt(rr)
            for x in range(max(cx - h, canvas.x0), min(cx + h, canvas.x1) + 1):  # one row of z per x
                hz = math.isqrt(rr - (x - cx) ** 2)
                za, zb = max(cz - hz, canvas.z0), min(cz + hz, canvas.z1)
                if za <= zb:
                    canvas.codes[x - canvas.x0, za - canvas.z0 : zb - canvas.z0 + 1, y - canvas.y0] = codes[self.type]

    def paint_column(self, column: list[str], x: int, z: int) -> None:
        cx, cy, cz = self.centre
        rr = self.radius**2 - (x - cx) ** 2 - (z - cz) ** 2
        if self.radius >= 0 and rr >= 0:
            h = math.isqrt(rr)
            ya, yb = max(cy - h, 0), min(cy + h, BUILD_HEIGHT - 1)
            if ya <= yb:
                column[ya : yb + 1] = [self.type] * (yb - ya + 1)

    def types(self) -> tuple[str, ...]:
        return (self.type,)


class _Line:
    """Malmo's DrawLine: float32 steps along the longest axis, rounded half up, and an extra
    block (x, y, previous z) where both x and z change, so that the line is 4-connected in plan.

    Every coordinate is monotonic in the step index, so the steps inside any box form an
    interval found by bisection: a line of any length costs only the blocks that are kept.
    """

    def __init__(self, type_: str, steptype: str, a: tuple[int, int, int], b: tuple[int, int, int]) -> None:
        self.type, self.steptype = type_, steptype
        self.a = np.array(a, dtype=np.float32)
        d = np.array([b[k] - a[k] for k in range(3)], dtype=np.float32)  # Java: (float)(x2 - x1)
        self.steps = max(int(np.abs(d).max()), 1)
        self.d = d / np.float32(self.steps)

    def coords(self, i: np.ndarray) -> np.ndarray:
        """(n, 3) blocks of steps `i`, as Malmo's Math.round(x1 + (float)i * dx)."""
        f = np.asarray(i).astype(np.float32)[:, None]
        return np.floor(self.a + f * self.d + np.float32(0.5)).astype(np.int64)

    def _coord(self, i: int, k: int) -> int:
        return int(self.coords(np.array([i]))[0, k])

    def _interval(self, k: int, lo: int, hi: int) -> tuple[int, int]:
        """The steps whose coordinate k lies in [lo, hi] (empty when first > last)."""
        n = self.steps
        if self.d[k] >= 0:
            first = _first(lambda i: self._coord(i, k) >= lo, n)
            last = _first(lambda i: self._coord(i, k) > hi, n) - 1
        else:
            first = _first(lambda i: self._coord(i, k) <= hi, n)
            last = _first(lambda i: self._coord(i, k) < lo, n) - 1
        return first, last

    def bounds(self, ylo: int, yhi: int) -> tuple[int, int, int, int] | None:
        first, last = self._interval(1, ylo, yhi)
        if first > last:
            return None
        ends = self.coords(np.array([max(first - 1, 0), first, last]))
        return int(ends[1:, 0].min()), int(ends[1:, 0].max()), int(ends[:, 2].min()), int(ends[:, 2].max())

    def points(self, lo: tuple[int, int, int] | None = None, hi: tuple[int, int, int] | None = None):
        """(pts (m, 3), is_step (m,)) in drawing order, only those inside the box lo..hi."""
        first, last = 0, self.steps
        if lo is not None:
            for k in (0, 1):
                a, b = self._interval(k, lo[k], hi[k])
                first, last = max(first, a), min(last, b)
            a, b = self._interval(2, lo[2], hi[2])  # an extra block has the previous step's z
            first, last = max(first, a), min(last, b + 1)
        if first > last:
            return np.zeros((0, 3), np.int64), np.zeros(0, bool)
        i = np.arange(first, last + 1)
        main, prev = self.coords(i), self.coords(np.maximum(i - 1, 0))
        extra = np.stack([main[:, 0], main[:, 1], prev[:, 2]], axis=1)
        has_extra = (main[:, 0] != prev[:, 0]) & (main[:, 2] != prev[:, 2])
        step = main[:, 1] != prev[:, 1]
        pts = np.stack([main, extra], axis=1).reshape(-1, 3)
        keep = np.stack([np.ones_like(has_extra), has_extra], axis=1).reshape(-1)
        steps = np.repeat(step, 2)
        pts, steps = pts[keep], steps[keep]
        if lo is not None:
            inside = ((pts >= np.array(lo)) & (pts <= np.array(hi))).all(axis=1)
            pts, steps = pts[inside], steps[inside]
        return pts, steps

    def paint(self, canvas: _Canvas, codes: dict[str, int]) -> None:
        pts, step = self.points((canvas.x0, canvas.y0, canvas.z0), (canvas.x1, canvas.y1, canvas.z1))
        if len(pts):
            value = np.where(step, codes[self.steptype], codes[self.type])
            canvas.codes[pts[:, 0] - canvas.x0, pts[:, 2] - canvas.z0, pts[:, 1] - canvas.y0] = value

    def paint_column(self, column: list[str], x: int, z: int) -> None:
        pts, step = self.points((x, 0, z), (x, BUILD_HEIGHT - 1, z))
        for (_, y, _), s in zip(pts.tolist(), step.tolist()):
            column[y] = self.steptype if s else self.type

    def types(self) -> tuple[str, ...]:
        return (self.type, self.steptype)


def _first(pred, n: int) -> int:
    """The smallest i in 0..n with pred(i) (pred monotonic: False then True), or n + 1."""
    lo, hi = 0, n + 1
    while lo < hi:
        mid = (lo + hi) // 2
        if pred(mid):
            hi = mid
        else:
            lo = mid + 1
    return lo


def line_points(a: tuple[int, int, int], b: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The voxels Malmo's DrawLine fills from a to b, and which of them are steps (y changed)."""
    return _Line("line", "step", a, b).points()


_Shape = _Cuboid | _Sphere | _Line


def _xyz(el: ET.Element, where: str, suffix: str = "") -> tuple[int, int, int]:
    return tuple(_int(el, a + suffix, where) for a in "xyz")


def _draw_block(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    if _local(el.tag) == "DrawContainer":
        notes.append("DrawContainer: drawn as its block; its contents are not imported")
    p = _xyz(el, where)
    return [_Cuboid(_type(el, where), p, p)]


def _draw_cuboid(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    a, b = _xyz(el, where, "1"), _xyz(el, where, "2")
    return [_Cuboid(_type(el, where), tuple(map(min, a, b)), tuple(map(max, a, b)))]


def _draw_sphere(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    return [_Sphere(_type(el, where), _xyz(el, where), _int(el, "radius", where))]


def _draw_line(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    main = _type(el, where)
    steptype = _type(el, where, "steptype") if el.get("steptype") else main
    return [_Line(main, steptype, _xyz(el, where, "1"), _xyz(el, where, "2"))]


_DRAWERS = {
    "DrawBlock": _draw_block,
    "DrawContainer": _draw_block,
    "DrawCuboid": _draw_cuboid,
    "DrawSphere": _draw_sphere,
    "DrawLine": _draw_line,
}
_NOT_IMPORTED = {
    "DrawEntity": "voxelhome has no entities",
    "DrawSign": "signs are not modelled",
}


Item = tuple[str, tuple[int, int, int]]  # Malmo type, Malmo (x, y, z)


def _read_handlers(path: Path, root: ET.Element, handlers: ET.Element | None, notes: list[str]):
    """Shapes in drawing order, items, and the maze, from ServerHandlers' own decorators only.

    An AnimationDecorator's nested DrawingDecorator is relative to the moving animation, so it
    is not read as part of the arena.
    """
    shapes: list[_Shape] = []
    items: list[Item] = []
    maze: _Maze | None = None
    drawings = 0
    for el in handlers if handlers is not None else []:
        tag = _local(el.tag)
        if tag == "DrawingDecorator":
            drawings += 1
            s, i = _read_drawing(path, el, drawings, notes)
            shapes += s
            items += i
        elif tag == "MazeDecorator":
            if maze is not None:
                notes.append("a second MazeDecorator is not imported")
                continue
            maze = _read_maze(path, el, notes)
            shapes += maze.shapes
        elif tag == "AnimationDecorator":
            notes.append("<AnimationDecorator> is not modelled: the blocks it draws move over time, so "
                         "they are left out")
        elif tag.endswith("Decorator"):
            notes.append(f"<{tag}> is not supported by the importer; the blocks it would add are missing")
    if not drawings and maze is None:
        raise MalmoError(_no_drawing_message(path, root))
    return shapes, items, maze


def _read_drawing(path: Path, decorator: ET.Element, di: int, notes: list[str]) -> tuple[list[_Shape], list[Item]]:
    """Shapes in drawing order and items (type, Malmo x, y, z) of one DrawingDecorator."""
    shapes, items, skipped = [], [], Counter()
    for i, el in enumerate(decorator, 1):
        tag = _local(el.tag)
        where = f"{path}: <{tag}> #{i} of DrawingDecorator {di}"
        if tag in _DRAWERS:
            shapes += _DRAWERS[tag](el, where, notes)
        elif tag == "DrawItem":
            items.append((_type(el, where), _xyz(el, where)))
        elif tag:
            skipped[tag] += 1
    for tag, n in skipped.items():
        why = _NOT_IMPORTED.get(tag, "not supported by the importer")
        notes.append(f"{n} <{tag}> element(s) skipped: {why}")
    return shapes, items


def _column(layers: list[str], shapes: list[_Shape], x: int, z: int) -> list[str]:
    """The Malmo blocks at y 0..255 of column (x, z) after drawing."""
    column = layers + ["air"] * (BUILD_HEIGHT - len(layers))
    for shape in shapes:
        shape.paint_column(column, x, z)
    return column


def _drop_items(items: list[Item], layers: list[str], shapes: list[_Shape], feet: int,
                notes: list[str]) -> list[tuple[str, tuple[int, int]]]:
    """Items voxelhome knows that fall, as DrawItem's entities do, to the agent's feet level.

    Returns (voxelhome name, Malmo (x, z)) of each.
    """
    unknown = sorted({t for t, _ in items if t not in ITEM_NAMES})
    if unknown:
        known = ", ".join(ITEM_NAMES)
        notes.append(f"items voxelhome does not have, skipped: {', '.join(unknown)} (it knows {known})")
    columns: dict[tuple[int, int], list[str]] = {}
    kept, buried, elsewhere = [], 0, Counter()
    for t, (x, y, z) in items:
        if t not in ITEM_NAMES:
            continue
        column = columns.get((x, z)) or columns.setdefault((x, z), _column(layers, shapes, x, z))
        y = min(y, BUILD_HEIGHT)
        if 0 <= y < BUILD_HEIGHT and _solid(column[y]):
            buried += 1
            continue
        while y > 0 and not _holds(column[y - 1]):
            y -= 1
        if y == feet:
            kept.append((ITEM_NAMES[t], (x, z)))
        else:
            elsewhere[y] += 1
    if buried:
        notes.append(f"{buried} item(s) drawn inside a solid block, skipped")
    if elsewhere:
        where = ", ".join(f"{n} at y={y}" for y, n in sorted(elsewhere.items()))
        notes.append(f"item(s) that fall to another level than the agent's feet (y={feet}) skipped: {where}")
    return kept


class _Palette:
    """Malmo block names <-> small integer codes, in order of first use."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.codes: dict[str, int] = {}

    def code(self, name: str) -> int:
        if name not in self.codes:
            self.codes[name] = len(self.names)
            self.names.append(name)
        return self.codes[name]


# -- world ---------------------------------------------------------------------------------------------
def _build_world(path: Path, layers: list[str], shapes: list[_Shape], items: list[tuple[str, tuple[int, int]]],
                 agent: tuple[int, int, int], margin: int, notes: list[str]):
    """The cropped World, the Malmo (x, z) of its cell (0, 0), its Malmo codes and palette."""
    x, feet, z = agent
    y0 = feet - 1
    y1 = min(y0 + 2, BUILD_HEIGHT - 1)
    palette = _Palette()
    level_names = [layers[y] if 0 <= y < len(layers) else "air" for y in range(y0, y0 + 3)]
    background = [palette.code(n) for n in level_names]
    kept = [(x, z)] + [cell for _, cell in items]  # in the world even where nothing is drawn
    boxes = [b for b in (s.bounds(y0, y1) for s in shapes) if b is not None]
    boxes += [(cx, cx, cz, cz) for cx, cz in kept]
    x0, x1 = min(b[0] for b in boxes) - margin, max(b[1] for b in boxes) + margin  # Python ints: no wrap
    z0, z1 = min(b[2] for b in boxes) - margin, max(b[3] for b in boxes) + margin
    w, d = x1 - x0 + 1, z1 - z0 + 1
    if max(w, d) > MAX_SIDE:
        raise MalmoError(
            f"{path}: the drawing spans {w:,} x {d:,} blocks at the agent's levels (Malmo y {y0}..{y0 + 2}); "
            f"the importer builds worlds of up to {MAX_SIDE} per side (larger ones take the environment "
            f"more than 2 s to build)"
        )
    codes = np.empty((w, d, 3), dtype=np.int32)
    codes[:] = np.asarray(background, dtype=np.int32)
    canvas = _Canvas(codes, x0, z0, y0)
    for shape in shapes:
        for t in shape.types():
            palette.code(t)
        shape.paint(canvas, palette.codes)
    keep = _crop(canvas, background, kept, margin)
    codes = canvas.codes[keep]
    origin = (x0 + keep[0].start, z0 + keep[1].start)
    voxels = _voxels(codes, palette, notes)
    local_items = [(t, (ix - origin[0], iz - origin[1])) for t, (ix, iz) in items]
    _place_items(voxels, local_items, notes)
    world = World(voxels, name=path.stem)
    _note_open_ground(world, level_names, margin, notes)
    world.landmarks = _marker_landmarks(world, codes, palette, background, local_items)
    return world, origin, codes, palette


def _crop(canvas: _Canvas, background: list[int], cells: list[tuple[int, int]], margin: int) -> tuple[slice, slice]:
    """The bounding box of what differs from the generator's ground, plus `cells` and `margin`."""
    mask = (canvas.codes != np.asarray(background)).any(axis=2)
    for cx, cz in cells:
        mask[cx - canvas.x0, cz - canvas.z0] = True
    xs, zs = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    w, d = mask.shape
    return (slice(max(int(xs[0]) - margin, 0), min(int(xs[-1]) + 1 + margin, w)),
            slice(max(int(zs[0]) - margin, 0), min(int(zs[-1]) + 1 + margin, d)))


def _note_open_ground(world: World, ground: list[str], margin: int, notes: list[str]) -> None:
    """Warn where walkable ground continues past the world's edge, which voxelhome makes wall."""
    if not (_holds(ground[0]) and not _solid(ground[1]) and not _solid(ground[2])):
        return
    walk = ~world.blocked & (world.voxels[:, :, 0] != AIR)
    edge = np.zeros_like(walk)
    edge[[0, -1], :] = True
    edge[:, [0, -1]] = True
    n = int((walk & edge).sum())
    if n:
        how = (f"margin={margin} keeps {margin} cell(s) of it" if margin else
               "load_mission(..., margin=N) or world.margin = N in a scenario keeps N cells of it")
        notes.append(f"the generator's {ground[0]} floor continues past the drawing ({n} walkable cell(s) on the "
                     f"world's edge lead onto it), but outside the world is wall here; {how}")


def _voxels(codes: np.ndarray, palette: _Palette, notes: list[str]) -> np.ndarray:
    """voxelhome block ids for the Malmo codes; solid blocks always block at feet and head."""
    _note_block_types(codes, palette, notes)
    floor_lut = np.array([BY_NAME[_vh_name(n)].id for n in palette.names], dtype=np.uint8)
    body_lut = np.array([BY_NAME[_vh_body_name(n)].id for n in palette.names], dtype=np.uint8)
    voxels = body_lut[codes]
    voxels[:, :, 0] = floor_lut[codes[:, :, 0]]
    return voxels


def _note_block_types(codes: np.ndarray, palette: _Palette, notes: list[str]) -> None:
    """One note per kind of block name the import changes, naming the Malmo types."""
    used = [palette.names[c] for c in np.unique(codes)]
    body = [palette.names[c] for c in np.unique(codes[:, :, 1:])]
    unknown = sorted(n for n in used if n not in BLOCK_NAMES and n not in _PASSABLE)
    passable = sorted(n for n in used if n in _PASSABLE)
    walled = sorted(n for n in body if n in BLOCK_NAMES and _vh_body_name(n) != _vh_name(n))
    if unknown:
        notes.append(
            f"blocks voxelhome does not have: {', '.join(unknown)}; "
            f"imported as 'unknown' (solid: it blocks at feet or head level)"
        )
    if passable:
        notes.append(f"passable blocks voxelhome does not have: {', '.join(passable)}; imported as air")
    if walled:
        notes.append(
            f"solid blocks at feet or head level whose voxelhome type is walkable: {', '.join(walled)}; "
            f"imported there as 'unknown' so that they block"
        )


def _vh_name(malmo: str) -> str:
    if malmo in BLOCK_NAMES:
        return BLOCK_NAMES[malmo]
    return "air" if malmo in _PASSABLE else "unknown"


def _vh_body_name(malmo: str) -> str:
    """At feet and head level a solid Malmo block must block, whatever voxelhome calls it."""
    name = _vh_name(malmo)
    return "unknown" if _solid(malmo) and not BY_NAME[name].blocks_movement else name


def _place_items(voxels: np.ndarray, items: list[tuple[str, tuple[int, int]]], notes: list[str]) -> None:
    """Items lie at feet level, where they fell; one on another item is skipped."""
    buried = 0
    for name, (x, y) in items:
        if voxels[x, y, FEET] == AIR:
            voxels[x, y, FEET] = BY_NAME[name].id
        else:
            buried += 1
    if buried:
        notes.append(f"{buried} item(s) on another item (voxelhome holds one a cell), skipped")


# -- MazeDecorator -------------------------------------------------------------------------------------
@dataclass
class _Maze:
    shapes: list[_Shape]
    start: tuple[float, float, float]  # where MazeDecorator puts the agent (Malmo position)
    quit: tuple[tuple[float, float, float], float, str] | None  # AddQuitProducer: point, tolerance, description


@dataclass
class _MazeBlock:
    type: str
    height: int
    fixed_to_edge: bool = False


def _read_maze(path: Path, el: ET.Element, notes: list[str]) -> _Maze:
    """A maze from the decorator's own parameters (size, blocks, start and end, gaps, seed).

    Malmo draws it with Java's random numbers; here a seeded numpy generator lays out a maze
    of the same kind: the gap cells are removed one at a time in random order, each only if a
    path from the start to the end remains, and the shortest path is the optimal path.
    """
    where = f"{path}: <MazeDecorator>"
    size = _find(el, "SizeAndPosition")
    if size is None:
        raise MalmoError(f"{where} has no <SizeAndPosition>")
    sw = f"{where} <SizeAndPosition>"
    w, l = _int(size, "width", sw, 10), _int(size, "length", sw, 10)
    height, scale = _int(size, "height", sw, 100), _int(size, "scale", sw, 1)
    xo, yo, zo = _int(size, "xOrigin", sw, 0), _int(size, "yOrigin", sw, 55), _int(size, "zOrigin", sw, 0)
    if w < 1 or l < 1 or w * l < 2 or scale < 1 or height < 0:
        raise MalmoError(f"{sw}: width={w}, length={l}, scale={scale}, height={height}: a maze needs at least "
                         f"two cells, a scale of at least 1 and a height of at least 0")
    if w * l > MAX_MAZE_CELLS:
        raise MalmoError(f"{sw}: a maze of {w} x {l} cells; the importer generates up to {MAX_MAZE_CELLS:,} cells")
    seed = _maze_seed(el, "Seed", where)
    material_seed = _maze_seed(el, "MaterialSeed", where)
    if seed is None:
        notes.append("MazeDecorator Seed is random (a new maze every mission); seed 0 is used here")
        seed = 0
    rng = np.random.default_rng(seed)
    material = np.random.default_rng(material_seed if material_seed is not None else [seed, 1])
    blocks = {}
    for name in ("StartBlock", "EndBlock", "PathBlock", "FloorBlock", "GapBlock", "OptimalPathBlock"):
        b = _find(el, name)  # a SubgoalBlock marks cells of the optimal path: drawn as the optimal path here
        if b is None:
            if name == "OptimalPathBlock":
                continue
            raise MalmoError(f"{where} has no <{name}>")
        bw = f"{where} <{name}>"
        types = (b.get("type") or "").split() or ["air"]
        h = _int(b, "height", bw, 1)
        var = _int(b, "heightVariance", bw, 0)
        if var:
            h += int(rng.integers(-abs(var), abs(var) + 1))
        fixed = (b.get("fixedToEdge") or "false").strip() in ("true", "1")
        blocks[name] = _MazeBlock(types[int(material.integers(len(types)))].removeprefix("minecraft:"), h, fixed)
    optimal = blocks.get("OptimalPathBlock", blocks["PathBlock"])
    blocks["OptimalPathBlock"] = optimal
    gap = _find(el, "GapProbability")
    gw = f"{where} <GapProbability>"
    p = _number({"value": (gap.text or "").strip()}, "value", gw) if gap is not None else 0.0  # its text
    variance = _number(gap, "variance", gw, 0.0) if gap is not None else 0.0
    diagonal_el = _find(el, "AllowDiagonalMovement")
    diagonal = diagonal_el is not None and (diagonal_el.text or "").strip() in ("true", "1")
    if diagonal:
        notes.append("MazeDecorator AllowDiagonalMovement: the maze may need diagonal steps, which voxelhome lacks")
    if _find(el, "Waypoints") is not None:
        notes.append("MazeDecorator Waypoints are not imported")
    open_, start, end, path_cells = _maze_layout(
        w, l, p, variance, blocks["StartBlock"].fixed_to_edge, blocks["EndBlock"].fixed_to_edge, diagonal, rng)
    notes.append(
        f"MazeDecorator: the {w} x {l} maze is generated here from its size, blocks, start and end, gap "
        f"probability and seed (seed {seed}); the layout is not Malmo's exact draw. The agent is placed on "
        f"its start block"
    )

    def kind(cx: int, cz: int) -> _MazeBlock:
        if (cx, cz) == start:
            return blocks["StartBlock"]
        if (cx, cz) == end:
            return blocks["EndBlock"]
        if not open_[cx][cz]:
            return blocks["GapBlock"]
        return optimal if (cx, cz) in path_cells else blocks["PathBlock"]

    x1, z1 = xo + w * scale - 1, zo + l * scale - 1
    shapes: list[_Shape] = []
    if height > 0:
        shapes.append(_Cuboid("air", (xo, yo, zo), (x1, yo + height - 1, z1)))
    shapes.append(_Cuboid(blocks["FloorBlock"].type, (xo, yo, zo), (x1, yo, z1)))
    for cz in range(l):  # one cuboid per run of equal cells along x
        cx = 0
        while cx < w:
            b, run = kind(cx, cz), 1
            while cx + run < w and kind(cx + run, cz) == b:
                run += 1
            if b.height >= 1:
                shapes.append(_Cuboid(b.type, (xo + cx * scale, yo + 1, zo + cz * scale),
                                      (xo + (cx + run) * scale - 1, yo + b.height, zo + (cz + 1) * scale - 1)))
            cx += run
    begin = (scale * (start[0] + 0.5) + xo, 1 + yo + blocks["StartBlock"].height, scale * (start[1] + 0.5) + zo)
    quit = None
    producer = _find(el, "AddQuitProducer")
    if producer is not None:
        goal = (scale * (end[0] + 0.5) + xo, 1 + optimal.height + yo, scale * (end[1] + 0.5) + zo)
        quit = (goal, 0.5 + scale / 2.0, producer.get("description") or "")
    return _Maze(shapes, begin, quit)


def _maze_seed(el: ET.Element, name: str, where: str) -> int | None:
    """A Seed or MaterialSeed: an integer, or None for "random" or absent."""
    found = _find(el, name)
    text = (found.text or "").strip() if found is not None else "random"
    if text == "random":
        return None
    if not re.fullmatch(r"[0-9]{1,19}", text):
        raise MalmoError(f"{where} <{name}>: {text[:40]!r} is neither \"random\" nor a whole number")
    return int(text)


def _maze_layout(w: int, l: int, p: float, variance: float, start_fixed: bool, end_fixed: bool,
                 diagonal: bool, rng: np.random.Generator):
    """(open[x][z], start, end, optimal path cells) of a w x l maze, as MazeDecorator lays it out."""
    p = min(max(p + (rng.random() - 0.5) * 2 * variance, 0.0), 1.0)
    gaps = int(w * l * p)
    if w * l - gaps < 2:
        gaps = w * l - max(l, 2)
    start = (int(rng.integers(w)), 0 if start_fixed else int(rng.integers(l)))
    end = start
    while end == start:  # w * l >= 2, so a different cell exists
        end = (int(rng.integers(w)), l - 1 if end_fixed else int(rng.integers(l)))
    open_ = [[True] * l for _ in range(w)]
    path = _maze_path(open_, start, end, diagonal)
    removed = 0
    for index in rng.permutation(w * l).tolist():
        if removed >= gaps:
            break
        cell = (index % w, index // w)
        if cell in (start, end):
            continue
        open_[cell[0]][cell[1]] = False
        if cell in path:
            found = _maze_path(open_, start, end, diagonal)
            if found is None:
                open_[cell[0]][cell[1]] = True
                continue
            path = found
        removed += 1
    return open_, start, end, path


def _maze_path(open_: list[list[bool]], start, end, diagonal: bool) -> set[tuple[int, int]] | None:
    """The cells of a shortest path from start to end through open cells (breadth first), or None."""
    w, l = len(open_), len(open_[0])
    steps = [(1, 0), (-1, 0), (0, 1), (0, -1)] + ([(1, 1), (1, -1), (-1, 1), (-1, -1)] if diagonal else [])
    prev = {start: None}
    queue = deque([start])
    while queue:
        c = queue.popleft()
        if c == end:
            break
        for dx, dz in steps:
            n = (c[0] + dx, c[1] + dz)
            if 0 <= n[0] < w and 0 <= n[1] < l and open_[n[0]][n[1]] and n not in prev:
                prev[n] = c
                queue.append(n)
    if end not in prev:
        return None
    cells, c = set(), end
    while c is not None:
        cells.add(c)
        c = prev[c]
    return cells


# -- landmarks, mission ends and hazards ------------------------------------------------------------------
def _marker_landmarks(
    world: World, codes: np.ndarray, palette: _Palette, background: list[int], items: list[tuple[str, tuple[int, int]]]
) -> dict[str, tuple[int, int]]:
    """Landmarks at rare blocks drawn at floor or feet level, and at items, named after them.

    A block type drawn on at most MARKER_MAX_CELLS cells is a marker (a destination block, a
    start block); its landmark is its cell when walkable, else the first walkable neighbour.
    """
    groups: dict[str, list[tuple[int, int]]] = {}
    for code in dict.fromkeys(np.unique(codes[:, :, :2]).tolist()):
        name = palette.names[code]
        if name == "air" or code in background[:2]:
            continue
        xs, ys = np.nonzero((codes[:, :, 0] == code) | (codes[:, :, 1] == code))
        if len(xs) > MARKER_MAX_CELLS:
            continue
        groups[name] = sorted(zip(xs.tolist(), ys.tolist()), key=lambda c: (c[1], c[0]))
    for name, cell in items:
        groups.setdefault(name, []).append(cell)
    landmarks: dict[str, tuple[int, int]] = {}
    for name, cells in groups.items():
        if len(cells) > MARKER_MAX_CELLS or name == "start":
            continue
        spots = [s for s in (_walkable_near(world, c) for c in cells) if s is not None]
        for i, spot in enumerate(spots, 1):
            landmarks.setdefault(name if len(spots) == 1 else f"{name}_{i}", spot)
    return landmarks


def _walkable_near(world: World, cell: tuple[int, int]) -> tuple[int, int] | None:
    x, y = cell
    for dx, dy in ((0, 0), *zip(HEADING_DX, HEADING_DY)):
        if not world.is_blocked(x + dx, y + dy):
            return x + dx, y + dy
    return None


_READ_HANDLERS = {"AgentQuitFromTouchingBlockType", "RewardForTouchingBlockType", "AgentQuitFromReachingPosition",
                  "RewardForReachingPosition", "RewardForMissionEnd", "RewardForSendingCommand"}


def _mission_ends(path: Path, agent: ET.Element, maze: _Maze | None, world: World, codes: np.ndarray,
                  palette: _Palette, origin: tuple[int, int], feet: int, start: tuple[int, int, int],
                  notes: list[str]) -> tuple[tuple[MissionEnd, ...], float, str | None]:
    """The first agent's terminal cells with their rewards, its step reward and goal landmark.

    A cell ends the mission where the agent touches a quit block (the blocks under its feet,
    at its feet and at its head; with ContinuousMovementCommands also a solid one it walks
    into from the next cell), stands within a quit marker's tolerance, or touches lava (death).
    """
    handlers = _find(agent, "AgentHandlers")
    found = {_local(e.tag) for e in handlers.iter()} if handlers is not None else set()
    others = sorted(t for t in found if t.startswith(("RewardFor", "AgentQuitFrom")) and t not in _READ_HANDLERS)
    if others:
        notes.append(f"mission handlers not imported: {', '.join(others)}")
    where = f"{path}: <AgentHandlers>"
    continuous = "ContinuousMovementCommands" in found
    walk = ~world.blocked

    def touching(types: list[str]) -> np.ndarray:
        mask = np.zeros(walk.shape, bool)
        for t in types:
            code = palette.codes.get(t)
            if code is None or t == "air":
                continue
            at = codes == code
            mask |= at.any(axis=2) & walk
            if continuous:  # walking against a solid block touches it
                wall = (at[:, :, 1] | at[:, :, 2]) & world.blocked
                mask |= _grow(wall) & walk
        return mask

    w, d = walk.shape
    cx = origin[0] + np.arange(w)[:, None] + 0.5
    cz = origin[1] + np.arange(d)[None, :] + 0.5

    def within(point: tuple[float, float, float], tolerance: float) -> np.ndarray:
        mx, my, mz = point
        return ((cx - mx) ** 2 + (feet - my) ** 2 + (cz - mz) ** 2 <= tolerance**2) & walk

    def marker(el: ET.Element, i: int, tag: str, tolerance_default: float | None):
        mw = f"{where} <{tag}> Marker #{i}"
        return (tuple(_number(el, a, mw) for a in "xyz"), abs(_number(el, "tolerance", mw, tolerance_default)), mw)

    step = 0.0
    for el in _children(handlers, "RewardForSendingCommand"):
        step += _number(el, "reward", f"{where} <RewardForSendingCommand>", -1.0, _MAX_REWARD)
    death, on_end = 0.0, {}
    for el in _children(handlers, "RewardForMissionEnd"):
        ew = f"{where} <RewardForMissionEnd>"
        death += _number(el, "rewardForDeath", ew, 0.0, _MAX_REWARD)
        for r in _children(el, "Reward"):
            on_end[r.get("description") or ""] = _number(r, "reward", ew, None, _MAX_REWARD)
    touch_rewards = [(_types(b, f"{where} <RewardForTouchingBlockType> Block"),
                      _number(b, "reward", f"{where} <RewardForTouchingBlockType> Block", None, _MAX_REWARD),
                      b.get("behaviour") or "oncePerBlock")
                     for el in _children(handlers, "RewardForTouchingBlockType") for b in _children(el, "Block")]
    reach_rewards = []
    for el in _children(handlers, "RewardForReachingPosition"):
        for i, m in enumerate(_children(el, "Marker"), 1):
            point, tol, mw = marker(m, i, "RewardForReachingPosition", None)
            reach_rewards.append((point, tol, _number(m, "reward", mw, None, _MAX_REWARD)))

    terminal = np.zeros(walk.shape, bool)
    name = np.full(walk.shape, "", dtype=object)
    end_bonus = np.zeros(walk.shape)

    def mark(mask: np.ndarray, label: str, bonus: float) -> None:
        new = mask & ~terminal
        name[new], end_bonus[new] = label, bonus
        terminal[new] = True

    for el in _children(handlers, "AgentQuitFromTouchingBlockType"):
        for b in _children(el, "Block"):
            desc = b.get("description") or ""
            for t in _types(b, f"{where} <AgentQuitFromTouchingBlockType> Block"):
                mask = touching([t])
                if not mask.any():
                    notes.append(f"AgentQuitFromTouchingBlockType {t}: no walkable cell touches it")
                mark(mask, desc or t, on_end.get(desc, 0.0) if desc else 0.0)
    quits = [(marker(m, i, "AgentQuitFromReachingPosition", 0.5), m.get("description") or "")
             for el in _children(handlers, "AgentQuitFromReachingPosition")
             for i, m in enumerate(_children(el, "Marker"), 1)]
    if maze is not None and maze.quit is not None:
        quits.append(((maze.quit[0], maze.quit[1], "maze"), maze.quit[2]))
    for i, ((point, tol, _), desc) in enumerate(quits, 1):
        mask = within(point, tol)
        if not mask.any():
            notes.append(f"AgentQuitFromReachingPosition ({point[0]:g}, {point[1]:g}, {point[2]:g}): no walkable "
                         f"cell of the world lies within its tolerance {tol:g}")
        mark(mask, desc or f"position_{i}", on_end.get(desc, 0.0) if desc else 0.0)
    mark(touching(list(_DEADLY)), "death", death)

    reward = np.where(terminal, step + end_bonus, 0.0)
    for types, r, behaviour in touch_rewards:
        mask = touching(types)
        reward[mask & terminal] += r
        if (mask & ~terminal).any():
            notes.append(f"RewardForTouchingBlockType {' '.join(types)} ({r:+g}, {behaviour}) is not imported where "
                         f"it does not end the mission: voxelhome's state does not remember what was touched")
    for point, tol, r in reach_rewards:
        mask = within(point, tol)
        reward[mask & terminal] += r
        if (mask & ~terminal).any():
            notes.append(f"RewardForReachingPosition ({point[0]:g}, {point[1]:g}, {point[2]:g}) ({r:+g}) is not "
                         f"imported where it does not end the mission: voxelhome's state does not remember it")
    if terminal[start[0], start[1]]:
        notes.append(f"the agent starts on a cell that ends the mission ({name[start[0], start[1]]})")

    groups: dict[tuple[str, float], list[tuple[int, int]]] = {}
    xs, ys = np.nonzero(terminal)
    for x, y in sorted(zip(xs.tolist(), ys.tolist()), key=lambda c: (c[1], c[0])):
        groups.setdefault((name[x, y], float(reward[x, y])), []).append((x, y))
    best = max((r for _, r in groups if r > 0), default=None)
    ends = tuple(MissionEnd(n, tuple(cells), r, r == best) for (n, r), cells in groups.items())
    return ends, step, _goal_landmark(world, ends, start)


def _goal_landmark(world: World, ends: tuple[MissionEnd, ...], start: tuple[int, int, int]) -> str | None:
    """The landmark of the best end's cell nearest the start (an existing one where it lies)."""
    best = [(abs(x - start[0]) + abs(y - start[1]), (y, x), e.name) for e in ends if e.success for x, y in e.cells]
    if not best:
        return None
    _, (y, x), label = min(best)
    for existing, cell in world.landmarks.items():
        if cell == (x, y) and existing == label:
            return existing
    label = label if label not in world.landmarks else f"{label}_goal"
    world.landmarks[label] = (x, y)
    return label


def _grow(mask: np.ndarray) -> np.ndarray:
    """The 4-neighbours of `mask`'s cells."""
    out = np.zeros_like(mask)
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def _reachable(world: World, cell: tuple[int, int]) -> np.ndarray:
    """The free cells 4-connected to `cell` (scipy's labelling: fast on large worlds)."""
    labels, _ = ndimage.label(~world.blocked)
    label = labels[cell]
    return labels == label if label else np.zeros(world.blocked.shape, bool)


def _note_hazards(world: World, start: tuple[int, int], notes: list[str]) -> None:
    """One note on walkable cells Malmo's agent would fall from or swim in (not modelled)."""
    free, reach, v = ~world.blocked, _reachable(world, start), world.voxels
    kinds = {"no floor (the agent would fall)": free & (v[:, :, 0] == AIR)}
    for name in UNMODELLED_HAZARDS:
        bid = BY_NAME[name].id
        kinds[name] = free & ((v[:, :, 0] == bid) | (v[:, :, FEET] == bid))
    parts = [
        f"{int(m.sum())} with {kind} ({int((m & reach).sum())} reachable from the start)"
        for kind, m in kinds.items()
        if m.any()
    ]
    if parts:
        notes.append("falling and water are not modelled; walkable cells: " + ", ".join(parts))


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
