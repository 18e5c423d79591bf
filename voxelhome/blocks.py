"""Block types: the small integer ids stored in the voxel grid, and what each one does.

Each type answers the two questions movement and tasks ask of a block (does it block the
agent, can it be picked up) and carries a Minecraft-like colour for drawing. Names follow
Minecraft / Malmo where one exists so that mission files map onto them directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxelhome.errors import HouseError


@dataclass(frozen=True)
class BlockType:
    """One kind of block."""

    id: int
    name: str
    blocks_movement: bool
    pickable: bool
    color: tuple[int, int, int]
    char: str  # its character in ASCII plans and the "ansi" rendering
    hazard: bool = False  # stepping onto it (underfoot or at feet level) ends the episode


_TYPES = [
    BlockType(0, "air", False, False, (0, 0, 0), "."),
    BlockType(1, "planks", False, False, (162, 130, 78), "_"),  # floor
    BlockType(2, "stone", True, False, (125, 125, 125), "#"),  # wall
    BlockType(3, "glass", True, False, (175, 213, 219), "="),
    BlockType(4, "door", False, False, (140, 95, 50), "D"),  # an open doorway
    BlockType(5, "table", True, False, (110, 75, 40), "T"),
    BlockType(6, "bed", True, False, (180, 40, 40), "B"),
    BlockType(7, "sofa", True, False, (60, 90, 160), "S"),
    BlockType(8, "chest", True, False, (150, 100, 30), "C"),
    BlockType(9, "obstacle", True, False, (25, 25, 32), "X"),  # what users drop in the way: charcoal, like no other block
    BlockType(10, "carpet", False, False, (200, 60, 120), "c"),  # walkable decoration
    BlockType(11, "cup", False, True, (240, 240, 240), "u"),  # pickable items lie on the floor
    BlockType(12, "book", False, True, (90, 50, 160), "k"),
    BlockType(13, "apple", False, True, (220, 30, 30), "a"),
    BlockType(14, "diamond", False, True, (90, 230, 230), "d"),
    BlockType(15, "grass", False, False, (95, 160, 60), "g"),
    BlockType(16, "dirt", False, False, (134, 96, 67), "r"),
    BlockType(17, "cobblestone", True, False, (110, 110, 110), "O"),
    BlockType(18, "sandstone", False, False, (216, 203, 155), "s"),
    BlockType(19, "lava", False, False, (230, 90, 20), "L", hazard=True),  # as in Malmo's missions
    BlockType(20, "water", False, False, (50, 90, 220), "W"),
    BlockType(21, "gold_block", True, False, (245, 205, 50), "G"),
    BlockType(22, "diamond_block", True, False, (100, 220, 210), "M"),
    BlockType(23, "lapis_block", True, False, (35, 65, 160), "P"),
    BlockType(24, "emerald_block", True, False, (40, 200, 90), "E"),
    BlockType(25, "log", True, False, (100, 80, 50), "l"),
    BlockType(26, "bookshelf", True, False, (130, 90, 50), "H"),
    BlockType(27, "plant", True, False, (40, 140, 40), "p"),
    BlockType(28, "unknown", True, False, (255, 0, 255), "?"),  # Malmo blocks we do not model
]

BLOCKS: tuple[BlockType, ...] = tuple(_TYPES)
BY_NAME: dict[str, BlockType] = {b.name: b for b in BLOCKS}
AIR = BY_NAME["air"].id
FLOOR = BY_NAME["planks"].id
WALL = BY_NAME["stone"].id
OBSTACLE = BY_NAME["obstacle"].id

# Lookup arrays indexed by block id, so movement checks are one numpy gather.
BLOCKS_MOVEMENT = np.array([b.blocks_movement for b in BLOCKS], dtype=bool)
PICKABLE = np.array([b.pickable for b in BLOCKS], dtype=bool)
HAZARDS = np.array([b.hazard for b in BLOCKS], dtype=bool)
COLORS = np.array([b.color for b in BLOCKS], dtype=np.uint8)
CHARS = np.array([b.char for b in BLOCKS])
ITEM_IDS: tuple[int, ...] = tuple(b.id for b in BLOCKS if b.pickable)


def block_id(name: str | int) -> int:
    """The id of a block given by name (or an id, checked).

    Raises:
        HouseError: for an unknown name, listing the known ones.
    """
    if isinstance(name, (int, np.integer)):
        if 0 <= int(name) < len(BLOCKS):
            return int(name)
        raise HouseError(f"unknown block id {name}; ids are 0..{len(BLOCKS) - 1}")
    try:
        return BY_NAME[name].id
    except KeyError:
        known = ", ".join(sorted(BY_NAME))
        raise HouseError(f"unknown block {name!r}; known blocks: {known}") from None
