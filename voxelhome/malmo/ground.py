"""The ground: the world generator's layers, where they run past the drawing, where one would fall.

Why a module: what Minecraft has where the mission draws nothing decides the crop, the
open-ground warning (`margin`) and the hazards voxelhome does not model (falling, water).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
from scipy import ndimage

from voxelhome.blocks import AIR, BY_NAME
from voxelhome.malmo.minecraft import BUILD_HEIGHT, UNMODELLED_HAZARDS, _holds, _solid
from voxelhome.malmo.parse import _children, _local
from voxelhome.world import FEET, World


# Numeric block ids in FlatWorldGenerator strings (Minecraft 1.8-1.12).
_FLAT_IDS = {
    0: "air", 1: "stone", 2: "grass", 3: "dirt", 4: "cobblestone", 5: "planks", 7: "bedrock",
    8: "flowing_water", 9: "water", 10: "flowing_lava", 11: "lava", 12: "sand", 13: "gravel",
    17: "log", 20: "glass", 22: "lapis_block", 24: "sandstone", 41: "gold_block", 49: "obsidian",
    57: "diamond_block", 79: "ice", 80: "snow", 82: "clay", 87: "netherrack", 98: "stonebrick",
    133: "emerald_block", 152: "redstone_block", 159: "stained_hardened_clay", 172: "hardened_clay",
}
DEFAULT_FLAT = "3;7,2*3,2;1;village"  # Malmo's default generatorString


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
