"""DrawingDecorator shapes (block, cuboid, sphere, line), each clipped to the canvas analytically.

Why a module: a shape can be far larger than the world kept (a line across the world border, a
sphere of radius 10^7), so no shape lists its voxels; each answers for a box or one column only.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from voxelhome.malmo.minecraft import BUILD_HEIGHT
from voxelhome.malmo.numbers import _int, _type, _xyz
from voxelhome.malmo.parse import _local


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


Item = tuple[str, tuple[int, int, int]]  # Malmo type, Malmo (x, y, z)
