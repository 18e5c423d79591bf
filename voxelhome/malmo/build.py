"""The World: shapes painted on the agent's three levels, cropped, mapped to voxelhome blocks.

Why a module: this is where Malmo coordinates become voxelhome cells (`origin`), the world's
size is bounded (`max_side`), and marker blocks and items become landmarks.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from voxelhome.blocks import AIR, BY_NAME
from voxelhome.errors import MalmoError
from voxelhome.malmo.ground import _note_open_ground
from voxelhome.malmo.minecraft import BLOCK_NAMES, BUILD_HEIGHT, _PASSABLE, _vh_body_name, _vh_name
from voxelhome.malmo.shapes import _Canvas, _Shape
from voxelhome.world import FEET, HEADING_DX, HEADING_DY, World


MARKER_MAX_CELLS = 3  # a block type drawn on at most this many cells marks a place: a landmark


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


def _build_world(path: Path, layers: list[str], shapes: list[_Shape], items: list[tuple[str, tuple[int, int]]],
                 agent: tuple[int, int, int], margin: int, notes: list[str], max_side: int):
    """The cropped World, the Malmo (x, z) of its cell (0, 0), its Malmo codes and palette.

    `max_side` is voxelhome.malmo.MAX_SIDE, passed at each call (a caller may raise it)."""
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
    if max(w, d) > max_side:
        raise MalmoError(
            f"{path}: the drawing spans {w:,} x {d:,} blocks at the agent's levels (Malmo y {y0}..{y0 + 2}); "
            f"the importer builds worlds of up to {max_side} per side (larger ones take the environment "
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
