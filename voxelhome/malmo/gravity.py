"""Falling, as Minecraft does after drawing: the agent and every DrawItem drop to what holds them.

Why a module: the agent's Placement and the items' positions are only where they start; where
they land decides the three levels the world keeps and which items are on the agent's level.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

from voxelhome.errors import MalmoError
from voxelhome.malmo.minecraft import BUILD_HEIGHT, ITEM_NAMES, _holds, _solid
from voxelhome.malmo.numbers import _number
from voxelhome.malmo.parse import _find
from voxelhome.malmo.shapes import Item, _Shape


_HEADING_OF_YAW = (2, 3, 0, 1)  # yaw 0, 90, 180, 270 -> south, west, north, east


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
