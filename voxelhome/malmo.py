"""Malmo mission XML import: a mission's drawn arena as a voxelhome World, with the agent's start.

Why: the SEAPoT paper's experiments ran in Project Malmo (Minecraft). Reading its mission files
lets the same arenas run here, without Minecraft, under voxelhome's discrete movement. Only what
discrete movement needs is kept: the three block levels around the agent's feet.

Axes. Malmo x (east) is voxelhome x; Malmo z (south) is voxelhome y; Malmo y (up) is voxelhome z,
with level 0 the floor under the agent (Malmo y = floor(Placement.y) - 1), level 1 its feet and
level 2 its head. Malmo yaw 0 faces south, 90 west, 180 north, 270 east. The horizontal extent is
cropped to the blocks that differ from the world generator's ground at those levels, plus the
agent's cell; outside it counts as wall, as everywhere in voxelhome.

Read: `FlatWorldGenerator` layers (the ground the drawing is made into), every `DrawingDecorator`
(`DrawCuboid`, `DrawBlock`, `DrawLine`, `DrawSphere`, `DrawItem`, and `DrawContainer` as its
block), `AgentStart/Placement` and `AgentStart/Inventory`, `About/Summary`. Lava is a hazard in
voxelhome too: stepping onto it ends the episode (`VoxelHomeEnv.hazard_reward`, -100 as in the
cliff-walking missions). Everything else that changes the world (other decorators and Draw
elements, other world generators, block types voxelhome lacks, falling, water) gives one
`MalmoImportWarning` per kind, also kept in `Mission.warnings`. A file that cannot be imported
raises `MalmoError` naming it.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from voxelhome.blocks import AIR, BY_NAME
from voxelhome.errors import MalmoError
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

# Numeric block ids in FlatWorldGenerator strings (Minecraft 1.8-1.12).
_FLAT_IDS = {
    0: "air", 1: "stone", 2: "grass", 3: "dirt", 4: "cobblestone", 5: "planks", 7: "bedrock",
    8: "flowing_water", 9: "water", 10: "flowing_lava", 11: "lava", 12: "sand", 13: "gravel",
    17: "log", 20: "glass", 22: "lapis_block", 24: "sandstone", 41: "gold_block", 49: "obsidian",
    57: "diamond_block", 79: "ice", 80: "snow", 82: "clay", 87: "netherrack", 98: "stonebrick",
    133: "emerald_block", 152: "redstone_block", 159: "stained_hardened_clay", 172: "hardened_clay",
}
DEFAULT_FLAT = "3;7,2*3,2;1;village"  # Malmo's default generatorString
MAX_SIDE = 2048  # largest drawing (blocks per side, at the agent's levels) the importer allocates
MARKER_MAX_CELLS = 3  # a block type drawn on at most this many cells marks a place: a landmark
_HEADING_OF_YAW = (2, 3, 0, 1)  # yaw 0, 90, 180, 270 -> south, west, north, east


class MalmoImportWarning(UserWarning):
    """Part of a mission the importer cannot represent; the import goes on without it."""


class InventoryItem(NamedTuple):
    """One `InventoryObject` of the agent's start inventory (Malmo names, not mapped)."""

    slot: int
    type: str
    quantity: int


@dataclass(frozen=True)
class Mission:
    """An imported mission: the world, the agent's start pose and what was left out.

    `origin` is the Malmo (x, z) of voxelhome cell (0, 0); `feet_y` is the Malmo y of level 1
    (the floor is `feet_y - 1`, the head `feet_y + 1`).
    """

    path: Path
    world: World
    start: tuple[int, int, int]  # (x, y, heading): 0 north, 1 east, 2 south, 3 west
    origin: tuple[int, int]
    feet_y: int
    inventory: tuple[InventoryItem, ...]
    warnings: tuple[str, ...]
    summary: str  # the mission's About/Summary text

    def to_malmo(self, x: int, y: int) -> tuple[int, int]:
        """The Malmo block (x, z) of voxelhome cell (x, y)."""
        return x + self.origin[0], y + self.origin[1]

    def from_malmo(self, x: float, z: float) -> tuple[int, int]:
        """The voxelhome cell (x, y) holding Malmo position (x, z) (maybe outside the world)."""
        return math.floor(x) - self.origin[0], math.floor(z) - self.origin[1]

    def describe(self) -> str:
        """One line: size, start, landmarks, number of warnings."""
        x, y, h = self.start
        heading = Heading(h).label
        marks = ", ".join(f"{n} {c}" for n, c in self.world.landmarks.items())
        return (
            f"{self.path.name}: {self.world.width} x {self.world.depth} cells, start ({x}, {y}) facing "
            f"{heading}, landmarks: {marks}; {len(self.warnings)} warning(s)"
        )


def load_mission(path: str | Path) -> Mission:
    """Read a Malmo mission file into a voxelhome World with the agent's start pose.

    Raises:
        MalmoError: missing file, not XML, not a <Mission>, no DrawingDecorator, no
            AgentSection/AgentStart/Placement, a bad attribute, or a start inside a block.
    """
    path, root = _read_root(path)
    decorators = _find_all(root, "DrawingDecorator")
    if not decorators:
        raise MalmoError(_no_drawing_message(path, root))
    agent = _agent_section(root, path)
    notes: list[str] = []
    if len(_children(root, "AgentSection")) > 1:
        notes.append(f"{len(_children(root, 'AgentSection'))} agents; only the first is imported")
    x, y_feet, z, heading = _placement(agent, path, notes)
    world, origin = _build_world(path, root, decorators, (x, y_feet, z), notes)
    start = (x - origin[0], z - origin[1], heading)
    if world.is_blocked(start[0], start[1]):
        raise MalmoError(f"{path}: the agent starts inside a solid block at Malmo ({x}, {y_feet}, {z})")
    world.landmarks = {"start": start[:2], **world.landmarks}
    _note_hazards(world, start[:2], notes)
    messages = tuple(f"{path.name}: {n}" for n in dict.fromkeys(notes))
    for message in messages:
        warnings.warn(message, MalmoImportWarning, stacklevel=2)
    summary = _find(root, "About", "Summary")
    text = (summary.text or "").strip() if summary is not None else ""
    return Mission(path, world, start, origin, y_feet, _inventory(agent, path), messages, text)


def read_inventory(path: str | Path) -> tuple[InventoryItem, ...]:
    """The first agent's start inventory; works on missions without a DrawingDecorator too."""
    path, root = _read_root(path)
    return _inventory(_agent_section(root, path), path)


# -- XML ---------------------------------------------------------------------------------------
def _local(tag: object) -> str:
    """An element's tag without its namespace (comments and the like give '')."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _children(el: ET.Element, name: str) -> list[ET.Element]:
    return [c for c in el if _local(c.tag) == name]


def _find(el: ET.Element, *names: str) -> ET.Element | None:
    """The first element down the path of local names, or None."""
    for name in names:
        found = _children(el, name)
        if not found:
            return None
        el = found[0]
    return el


def _find_all(root: ET.Element, name: str) -> list[ET.Element]:
    return [e for e in root.iter() if _local(e.tag) == name]


def _read_root(path: str | Path) -> tuple[Path, ET.Element]:
    path = Path(path)
    if not path.is_file():
        raise MalmoError(f"{path}: no such Malmo mission file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MalmoError(f"{path}: not a readable XML file ({exc})") from None
    if _local(root.tag) != "Mission":
        raise MalmoError(f"{path}: the root element is <{_local(root.tag)}>, not a Malmo <Mission>")
    return path, root


def _no_drawing_message(path: Path, root: ET.Element) -> str:
    others = sorted({_local(e.tag) for e in root.iter() if _local(e.tag).endswith("Decorator")})
    uses = f" (it uses {', '.join(others)}, which the importer does not read)" if others else ""
    return (
        f"{path}: no DrawingDecorator in ServerSection/ServerHandlers, so the mission draws no arena "
        f"to import{uses}; the importer needs a DrawingDecorator"
    )


def _agent_section(root: ET.Element, path: Path) -> ET.Element:
    agents = _children(root, "AgentSection")
    if not agents:
        raise MalmoError(f"{path}: no <AgentSection>; a Malmo mission needs one per agent")
    return agents[0]


def _number(el: ET.Element, name: str, where: str, default: float | None = None) -> float:
    raw = el.get(name)
    if raw is None:
        if default is None:
            raise MalmoError(f"{where} has no {name!r} attribute")
        return default
    try:
        return float(raw)
    except ValueError:
        raise MalmoError(f"{where}: {name}={raw!r} is not a number") from None


def _int(el: ET.Element, name: str, where: str, default: int | None = None) -> int:
    value = _number(el, name, where, None if default is None else float(default))
    if not value.is_integer():
        raise MalmoError(f"{where}: {name}={el.get(name)!r} is not an integer")
    return int(value)


def _type(el: ET.Element, where: str, attr: str = "type") -> str:
    value = (el.get(attr) or "").strip()
    if not value:
        raise MalmoError(f"{where} has no {attr!r} attribute")
    return value.removeprefix("minecraft:")


# -- agent ---------------------------------------------------------------------------------------
def _placement(agent: ET.Element, path: Path, notes: list[str]) -> tuple[int, int, int, int]:
    """Malmo block (x, y_feet, z) of the agent and its voxelhome heading."""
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
    return math.floor(x), math.floor(y), math.floor(z), _HEADING_OF_YAW[quarter % 4]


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


# -- world generator -------------------------------------------------------------------------------
def _background(root: ET.Element, y0: int, notes: list[str]) -> tuple[str, str, str]:
    """The Malmo block at each of the three levels before anything is drawn."""
    flat = _find_all(root, "FlatWorldGenerator")
    if not flat:
        found = sorted({_local(e.tag) for e in root.iter() if _local(e.tag).endswith("Generator")})
        notes.append(f"{', '.join(found) or 'no world generator'}: not modelled; undrawn space is air")
        return ("air", "air", "air")
    spec = flat[0].get("generatorString") or DEFAULT_FLAT
    try:
        layers = _flat_layers(spec)
    except ValueError:
        notes.append(f"cannot read FlatWorldGenerator generatorString {spec!r}; undrawn space is air")
        return ("air", "air", "air")
    return tuple(layers[y] if 0 <= y < len(layers) else "air" for y in range(y0, y0 + 3))


def _flat_layers(spec: str) -> list[str]:
    """Block names bottom-up from a superflat preset such as '3;7,220*1,5*3,2;3;'."""
    parts = spec.split(";")
    if len(parts) < 2:
        raise ValueError(spec)
    layers: list[str] = []
    for token in parts[1].split(","):
        match = re.fullmatch(r"\s*(?:(\d+)[*x])?\s*(?:minecraft:)?([a-z_]+|\d+)(?::\d+)?\s*", token)
        if match is None:
            raise ValueError(token)
        count, block = int(match.group(1) or 1), match.group(2)
        name = _FLAT_IDS.get(int(block), f"block#{block}") if block.isdigit() else block
        layers += [name] * count
    return layers


# -- drawing ---------------------------------------------------------------------------------------
@dataclass
class _Shape:
    """Voxels of one Malmo block type: a full box (points None) or listed points, Malmo coords."""

    type: str
    lo: np.ndarray  # (3,) x, y, z
    hi: np.ndarray
    points: np.ndarray | None = None  # (k, 3)


def _box(type_: str, a: tuple[int, int, int], b: tuple[int, int, int]) -> _Shape:
    return _Shape(type_, np.minimum(a, b), np.maximum(a, b))


def _points(type_: str, pts: np.ndarray) -> _Shape:
    return _Shape(type_, pts.min(axis=0), pts.max(axis=0), pts)


def _xyz(el: ET.Element, where: str, suffix: str = "") -> tuple[int, int, int]:
    return tuple(_int(el, a + suffix, where) for a in "xyz")


def _draw_block(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    if _local(el.tag) == "DrawContainer":
        notes.append("DrawContainer: drawn as its block; its contents are not imported")
    p = _xyz(el, where)
    return [_box(_type(el, where), p, p)]


def _draw_cuboid(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    return [_box(_type(el, where), _xyz(el, where, "1"), _xyz(el, where, "2"))]


def _draw_sphere(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    c = np.array(_xyz(el, where))
    r = _int(el, "radius", where)
    offsets = np.stack(np.meshgrid(*[np.arange(-r, r + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    inside = offsets[(offsets**2).sum(axis=1) <= r * r]
    return [_points(_type(el, where), c + inside)] if inside.size else []


def _draw_line(el: ET.Element, where: str, notes: list[str]) -> list[_Shape]:
    pts, step = line_points(_xyz(el, where, "1"), _xyz(el, where, "2"))
    main = _type(el, where)
    steptype = _type(el, where, "steptype") if el.get("steptype") else main
    shapes = [_points(main, pts[~step])]
    if step.any():
        shapes.append(_points(steptype, pts[step]))
    return shapes


def line_points(a: tuple[int, int, int], b: tuple[int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The voxels Malmo's DrawLine fills from a to b, and which of them are steps (y changed).

    Malmo rounds (float32, half up) along the longest axis and adds (x, y, previous z) where both
    x and z change, so the line is 4-connected in plan.
    """
    d = np.float32(b) - np.float32(a)
    steps = max(int(np.abs(d).max()), 1)
    d = d / np.float32(steps)
    out, step = [], []
    prev = a
    for i in range(steps + 1):
        x, y, z = (int(np.floor(np.float32(a[k]) + np.float32(i) * d[k] + np.float32(0.5))) for k in range(3))
        out.append((x, y, z))
        step.append(y != prev[1])
        if x != prev[0] and z != prev[2]:
            out.append((x, y, prev[2]))
            step.append(y != prev[1])
        prev = (x, y, z)
    return np.array(out, dtype=np.int64), np.array(step, dtype=bool)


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


def _read_drawing(
    path: Path, decorators: list[ET.Element], notes: list[str]
) -> tuple[list[_Shape], list[tuple[str, tuple[int, int, int]]]]:
    """Shapes in drawing order and items (type, Malmo x, y, z) from every DrawingDecorator."""
    shapes, items, skipped = [], [], Counter()
    for di, decorator in enumerate(decorators, 1):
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


def _clip(shape: _Shape, y0: int) -> _Shape | None:
    """The part of a shape at the three levels y0..y0+2, or None."""
    if shape.points is None:
        lo, hi = shape.lo.copy(), shape.hi.copy()
        lo[1], hi[1] = max(lo[1], y0), min(hi[1], y0 + 2)
        return _Shape(shape.type, lo, hi) if lo[1] <= hi[1] else None
    keep = shape.points[(shape.points[:, 1] >= y0) & (shape.points[:, 1] <= y0 + 2)]
    return _points(shape.type, keep) if len(keep) else None


class _Palette:
    """Malmo block names <-> small integer codes, in order of first use."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self._codes: dict[str, int] = {}

    def code(self, name: str) -> int:
        if name not in self._codes:
            self._codes[name] = len(self.names)
            self.names.append(name)
        return self._codes[name]


@dataclass
class _Canvas:
    """The Malmo blocks at the agent's three levels over the drawing's extent."""

    codes: np.ndarray  # int (w, d, 3)
    x0: int
    z0: int
    y0: int


def _canvas(path: Path, shapes: list[_Shape], cells: list[tuple[int, int]], y0: int, background: list[int]) -> _Canvas:
    los = [s.lo[[0, 2]] for s in shapes] + [np.array(c) for c in cells]
    his = [s.hi[[0, 2]] for s in shapes] + [np.array(c) for c in cells]
    lo, hi = np.min(los, axis=0), np.max(his, axis=0)
    w, d = (hi - lo + 1).tolist()
    if max(w, d) > MAX_SIDE:
        raise MalmoError(
            f"{path}: the drawing spans {w} x {d} blocks at the agent's levels; the importer handles "
            f"up to {MAX_SIDE} per side"
        )
    codes = np.empty((w, d, 3), dtype=np.int32)
    codes[:] = np.asarray(background, dtype=np.int32)
    return _Canvas(codes, int(lo[0]), int(lo[1]), y0)


def _paint(canvas: _Canvas, shape: _Shape, code: int) -> None:
    off = np.array([canvas.x0, canvas.y0, canvas.z0])
    if shape.points is None:
        lo, hi = shape.lo - off, shape.hi - off + 1
        canvas.codes[lo[0] : hi[0], lo[2] : hi[2], lo[1] : hi[1]] = code
    else:
        p = shape.points - off
        canvas.codes[p[:, 0], p[:, 2], p[:, 1]] = code


# -- world ---------------------------------------------------------------------------------------------
def _build_world(
    path: Path, root: ET.Element, decorators: list[ET.Element], agent: tuple[int, int, int], notes: list[str]
) -> tuple[World, tuple[int, int]]:
    """The cropped World and the Malmo (x, z) of its cell (0, 0)."""
    x, y_feet, z = agent
    y0 = y_feet - 1
    _note_other_decorators(root, notes)
    palette = _Palette()
    background = [palette.code(n) for n in _background(root, y0, notes)]
    shapes, items = _read_drawing(path, decorators, notes)
    shapes = [c for c in (_clip(s, y0) for s in shapes) if c is not None]
    items = _items_at_levels(items, y0, notes)
    kept_cells = [(x, z)] + [cell for _, cell in items]  # in the world even where nothing is drawn
    canvas = _canvas(path, shapes, kept_cells, y0, background)
    for shape in shapes:
        _paint(canvas, shape, palette.code(shape.type))
    keep = _crop(canvas, background, kept_cells)
    codes = canvas.codes[keep]
    origin = (canvas.x0 + keep[0].start, canvas.z0 + keep[1].start)
    voxels = _voxels(codes, palette, notes)
    local_items = [(t, (ix - origin[0], iz - origin[1])) for t, (ix, iz) in items]
    _place_items(voxels, local_items, notes)
    world = World(voxels, name=path.stem)
    world.landmarks = _marker_landmarks(world, codes, palette, background, local_items)
    return world, origin


def _note_other_decorators(root: ET.Element, notes: list[str]) -> None:
    for tag in sorted({_local(e.tag) for e in root.iter() if _local(e.tag).endswith("Decorator")}):
        if tag != "DrawingDecorator":
            notes.append(f"<{tag}> is not supported by the importer; the blocks it would add are missing")


def _items_at_levels(
    items: list[tuple[str, tuple[int, int, int]]], y0: int, notes: list[str]
) -> list[tuple[str, tuple[int, int]]]:
    """Items voxelhome knows, drawn at the three levels, as (voxelhome name, Malmo (x, z))."""
    unknown = sorted({t for t, _ in items if t not in ITEM_NAMES})
    if unknown:
        known = ", ".join(ITEM_NAMES)
        notes.append(f"items voxelhome does not have, skipped: {', '.join(unknown)} (it knows {known})")
    known = [(ITEM_NAMES[t], p) for t, p in items if t in ITEM_NAMES]
    outside = [t for t, (_, y, _) in known if not y0 <= y <= y0 + 2]
    if outside:
        notes.append(f"{len(outside)} item(s) drawn above or below the agent's levels skipped")
    return [(t, (x, z)) for t, (x, y, z) in known if y0 <= y <= y0 + 2]


def _crop(canvas: _Canvas, background: list[int], cells: list[tuple[int, int]]) -> tuple[slice, slice]:
    """The bounding box of what differs from the generator's ground, plus `cells` (Malmo x, z)."""
    mask = (canvas.codes != np.asarray(background)).any(axis=2)
    for cx, cz in cells:
        mask[cx - canvas.x0, cz - canvas.z0] = True
    xs, zs = np.nonzero(mask)
    return slice(int(xs.min()), int(xs.max()) + 1), slice(int(zs.min()), int(zs.max()) + 1)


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
    solid = malmo not in _FLUIDS and malmo not in _PASSABLE
    return "unknown" if solid and not BY_NAME[name].blocks_movement else name


def _place_items(voxels: np.ndarray, items: list[tuple[str, tuple[int, int]]], notes: list[str]) -> None:
    """Items lie at feet level (Malmo drops them there); one inside a block is skipped."""
    buried = 0
    for name, (x, y) in items:
        if voxels[x, y, FEET] == AIR:
            voxels[x, y, FEET] = BY_NAME[name].id
        else:
            buried += 1
    if buried:
        notes.append(f"{buried} item(s) inside a block or on another item, skipped")


# -- landmarks and hazards ---------------------------------------------------------------------------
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


def _note_hazards(world: World, start: tuple[int, int], notes: list[str]) -> None:
    """One note on walkable cells Malmo's agent would fall from or swim in (not modelled)."""
    free, reach, v = ~world.blocked, world.reachable(start), world.voxels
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
    "BLOCK_NAMES", "ITEM_NAMES", "InventoryItem", "MalmoImportWarning", "Mission", "line_points",
    "load_mission", "read_inventory", "reachable",
]
