"""Small merged meshes for the viewer's markers: boxes and flat arrows, many per mesh.

The agent, landmark tiles and SEAPoT's layers are drawn as a few meshes of many shapes each
(one node per layer, not one per cell), in the same unlit style as the house (`web.glb`).
Boxes get the house's fixed face shading, so a marker looks like a block.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from web.glb import colored_mesh, unlit_glb
from web.mesh import _NORMALS, _U, _V, FACE_SHADE


@dataclass(frozen=True)
class Shape:
    """Triangles with per-vertex sRGB colours (no normals: they are drawn unlit, `web.glb`)."""

    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) uint32
    colors: np.ndarray  # (V, 3) uint8

    def glb(self, opacity: float | None = None, double_sided: bool = False) -> bytes:
        return unlit_glb(colored_mesh(self.vertices, self.faces, self.colors), opacity, double_sided)

    @property
    def n_triangles(self) -> int:
        return len(self.faces)


def boxes(centers, sizes, colors, shade: bool = True) -> Shape:
    """Axis-aligned boxes, six quads each.

    Args:
        centers: (N, 3) box centres.
        sizes: (3,) one size for all, or (N, 3).
        colors: (3,) one colour for all, or (N, 3) uint8 sRGB.
        shade: darken side faces as the house does.
    """
    c = np.asarray(centers, np.float64).reshape(-1, 3)
    n = len(c)
    size = np.broadcast_to(np.asarray(sizes, np.float64), (n, 3))
    col = np.broadcast_to(np.asarray(colors, np.float64).reshape(-1, 3), (n, 3))
    lo = c - size / 2
    d = np.tile(np.arange(6), n)  # direction of each quad, box-major
    box = np.repeat(np.arange(n), 6)
    plane = lo[box] + np.maximum(_NORMALS[d], 0) * size[box]
    u, v = _U[d] * size[box], _V[d] * size[box]
    corners = np.stack([plane, plane + u, plane + u + v, plane + v], axis=1).reshape(-1, 3)
    factor = FACE_SHADE[d] if shade else np.ones(len(d))
    quad_col = np.clip(col[box] * factor[:, None], 0, 255).astype(np.uint8)
    return Shape(
        corners.astype(np.float32),
        _quad_faces(len(d)),
        np.repeat(quad_col, 4, axis=0),
    )


def flat_arrows(starts, ends, colors, width: float = 0.12, head_width: float = 0.32,
                head_length: float = 0.22) -> Shape:
    """Arrows lying flat (facing +Z) from `starts` to `ends`: a shaft quad and a head triangle.

    Args:
        starts, ends: (N, 3) points; only x and y set the direction, each arrow stays at its
            start's height.
        colors: (3,) or (N, 3) uint8 sRGB.
    """
    a = np.asarray(starts, np.float64).reshape(-1, 3)
    b = np.asarray(ends, np.float64).reshape(-1, 3).copy()
    b[:, 2] = a[:, 2]
    n = len(a)
    col = np.broadcast_to(np.asarray(colors, np.float64).reshape(-1, 3), (n, 3)).astype(np.uint8)
    along = b - a
    length = np.maximum(np.linalg.norm(along, axis=1, keepdims=True), 1e-9)
    fwd = along / length
    side = np.stack([-fwd[:, 1], fwd[:, 0], np.zeros(n)], axis=1)
    head = np.minimum(head_length, 0.6 * length)
    neck = b - fwd * head
    hw, hh = width / 2, head_width / 2
    verts = np.stack([a - side * hw, neck - side * hw, neck + side * hw, a + side * hw,
                      neck - side * hh, b, neck + side * hh], axis=1)  # (N, 7, 3)
    base = (np.arange(n, dtype=np.uint32) * 7)[:, None, None]
    faces = (base + np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]], np.uint32)).reshape(-1, 3)
    return Shape(verts.reshape(-1, 3).astype(np.float32), faces, np.repeat(col, 7, axis=0))


def merge(*shapes: Shape) -> Shape:
    """One shape of several."""
    offsets = np.cumsum([0] + [len(s.vertices) for s in shapes[:-1]])
    return Shape(
        np.concatenate([s.vertices for s in shapes]),
        np.concatenate([s.faces + np.uint32(o) for s, o in zip(shapes, offsets)]),
        np.concatenate([s.colors for s in shapes]),
    )


def _quad_faces(n_quads: int) -> np.ndarray:
    base = np.arange(n_quads, dtype=np.uint32)[:, None] * 4
    return np.concatenate([base + np.array([0, 1, 2], np.uint32), base + np.array([0, 2, 3], np.uint32)],
                          axis=1).reshape(-1, 3)
