"""The first agent's start inventory, and the part of it voxelhome's agent can hold.

Why a module: `read_inventory` works on missions the importer cannot build a world from, so the
inventory is read apart from the arena.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

from voxelhome.malmo.minecraft import ITEM_NAMES
from voxelhome.malmo.numbers import _int, _type
from voxelhome.malmo.parse import _find, _local


class InventoryItem(NamedTuple):
    """One `InventoryObject` of the agent's start inventory (Malmo names, not mapped)."""

    slot: int
    type: str
    quantity: int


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
