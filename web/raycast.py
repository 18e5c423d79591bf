"""Which voxel a click hit: a ray from the browser's camera walked through the voxel grid.

viser's scene-level click gives a ray (origin and direction in display coordinates), not a hit
point (DESIGN.md), so the server finds the first solid voxel along it with the grid traversal
of Amanatides and Woo: step from voxel boundary to voxel boundary, one axis at a time, and stop
at the first non-air voxel. The answer includes the face the ray entered by, so a click on a
wall's side can place a block against it, Minecraft-style.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxelhome.blocks import AIR


@dataclass(frozen=True)
class VoxelHit:
    """The first solid voxel along a ray.

    Attributes:
        x, y, z: the voxel (voxel coordinates: x east, y south, z up).
        normal: the voxel-space outward normal of the face the ray entered by, e.g. (0, 0, 1)
            for a top face.
        distance: the ray parameter at the entry point (in units of the direction's length).
    """

    x: int
    y: int
    z: int
    normal: tuple[int, int, int]
    distance: float

    @property
    def cell(self) -> tuple[int, int]:
        return self.x, self.y

    def adjacent(self) -> tuple[int, int, int]:
        """The voxel on the other side of the face that was hit (where a block would go)."""
        nx, ny, nz = self.normal
        return self.x + nx, self.y + ny, self.z + nz


def display_to_voxel(point: np.ndarray) -> np.ndarray:
    """Display coordinates (y flipped, see `web.mesh`) to continuous voxel coordinates."""
    p = np.asarray(point, dtype=np.float64)
    return p * np.array([1.0, -1.0, 1.0])


def raycast(voxels: np.ndarray, origin, direction, max_steps: int | None = None) -> VoxelHit | None:
    """The first non-air voxel hit by the ray `origin + t * direction`, t >= 0.

    Args:
        voxels: (W, D, H) block ids.
        origin: ray origin in display coordinates (as viser reports it).
        direction: ray direction in display coordinates (need not be normalised).
        max_steps: a bound on voxels visited (default: W + D + H + 3, enough for any ray).

    Returns:
        The hit, or None when the ray misses every solid voxel.
    """
    v = np.asarray(voxels)
    shape = np.array(v.shape, dtype=np.float64)
    o = display_to_voxel(origin)
    d = display_to_voxel(direction)
    if not np.any(d):
        return None
    t_enter, t_exit, axis_in = _clip_to_box(o, d, shape)
    if t_enter is None:
        return None
    t = max(t_enter, 0.0)
    p = o + t * d
    cell = np.clip(np.floor(p).astype(np.int64), 0, np.array(v.shape) - 1)
    step = np.sign(d).astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(d != 0, 1.0 / d, np.inf)
        next_boundary = cell + (step > 0)
        t_max = np.where(d != 0, (next_boundary - o) * inv, np.inf)
        t_delta = np.abs(inv)
    normal = np.zeros(3, np.int64)
    if t_enter >= 0 and axis_in is not None:
        normal[axis_in] = -step[axis_in]  # entered the grid through this side of the box
    limit = max_steps if max_steps is not None else int(shape.sum()) + 3
    for _ in range(limit):
        if v[cell[0], cell[1], cell[2]] != AIR:
            return VoxelHit(int(cell[0]), int(cell[1]), int(cell[2]), tuple(int(n) for n in normal), float(t))
        axis = int(np.argmin(t_max))
        t = float(t_max[axis])
        if t > t_exit:
            return None
        cell[axis] += step[axis]
        if not 0 <= cell[axis] < v.shape[axis]:
            return None
        t_max[axis] += t_delta[axis]
        normal[:] = 0
        normal[axis] = -step[axis]
    return None


def _clip_to_box(o: np.ndarray, d: np.ndarray, shape: np.ndarray) -> tuple[float | None, float, int | None]:
    """Slab test of the ray against [0, shape]: (t_enter, t_exit, entry axis) or (None, 0, None)."""
    t0, t1, axis_in = -np.inf, np.inf, None
    for a in range(3):
        if d[a] == 0.0:
            if not 0.0 <= o[a] <= shape[a]:
                return None, 0.0, None
            continue
        ta, tb = (0.0 - o[a]) / d[a], (shape[a] - o[a]) / d[a]
        lo, hi = min(ta, tb), max(ta, tb)
        if lo > t0:
            t0, axis_in = lo, a
        t1 = min(t1, hi)
    if t0 > t1 or t1 < 0:
        return None, 0.0, None
    return float(t0), float(t1), axis_in


AGENT_TOP = 2.6  # display z of the top of the agent's head (web.scene draws it from the floor's top, 1.0)


def agent_hit(origin, direction, cell: tuple[int, int], top: float = AGENT_TOP) -> float | None:
    """Where the ray enters the agent's body (a box over its cell, floor to head), or None.

    The agent is not a voxel, so `raycast` walks through it; a click on the agent must say so
    rather than edit whatever lies behind it.

    Returns:
        The ray parameter at the entry point (comparable to `VoxelHit.distance`), or None.
    """
    o = display_to_voxel(origin)
    d = display_to_voxel(direction)
    x, y = cell
    lo = np.array([x + 0.15, y + 0.15, 1.0])
    t_enter, t_exit, _ = _clip_to_box(o - lo, d, np.array([0.7, 0.7, top - 1.0]))
    if t_enter is None or t_exit < 0:
        return None
    return max(float(t_enter), 0.0)
