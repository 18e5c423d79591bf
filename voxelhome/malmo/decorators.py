"""ServerHandlers' decorators: DrawingDecorator elements in order, and MazeDecorator generated here.

Why a module: decorators are what draws the arena; this reads which ones there are, turns them
into shapes and items, and lays out a maze from its own parameters (not Malmo's exact draw).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voxelhome.errors import MalmoError
from voxelhome.malmo.numbers import _int, _number, _type, _xyz
from voxelhome.malmo.parse import _find, _local, _no_drawing_message
from voxelhome.malmo.shapes import _DRAWERS, Item, _Cuboid, _Shape


MAX_MAZE_CELLS = 10_000  # cells of a MazeDecorator the importer generates


_NOT_IMPORTED = {
    "DrawEntity": "voxelhome has no entities",
    "DrawSign": "signs are not modelled",
}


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
