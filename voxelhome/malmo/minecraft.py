"""What a Minecraft (1.11, Malmo's version) block is to voxelhome: its name here, solid or not.

Why a module: every other part of the importer asks these questions (drawing, falling, the
built voxels, the mission ends); keeping the vocabulary in one place keeps their answers equal.
"""

from __future__ import annotations

from voxelhome.blocks import BY_NAME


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


BUILD_HEIGHT = 256  # blocks exist at y 0..255 (Minecraft 1.11, Malmo's version)


def _solid(name: str) -> bool:
    """Blocks the agent's body (a full cube as far as movement goes)."""
    return name not in _FLUIDS and name not in _PASSABLE


def _holds(name: str) -> bool:
    """Something falling stops on it (carpets and fluids too, as voxelhome walks on them)."""
    return name != "air" and name not in _PASSABLE


def _vh_name(malmo: str) -> str:
    if malmo in BLOCK_NAMES:
        return BLOCK_NAMES[malmo]
    return "air" if malmo in _PASSABLE else "unknown"


def _vh_body_name(malmo: str) -> str:
    """At feet and head level a solid Malmo block must block, whatever voxelhome calls it."""
    name = _vh_name(malmo)
    return "unknown" if _solid(malmo) and not BY_NAME[name].blocks_movement else name
