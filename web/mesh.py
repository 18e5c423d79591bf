"""The house as one triangle mesh of exposed voxel faces, with Minecraft-like per-vertex colours.

A voxel grid of a few thousand blocks drawn as one box per voxel is slow to build and slow to
render (DESIGN.md: ~2.3 s for 64x64x8 with trimesh boxes). Only faces between a solid voxel
and air can ever be seen, so the mesh keeps those: for each of the six directions one numpy
comparison of the grid with its shifted self finds them. Every face gets its own four vertices
(nothing shared), so per-vertex colours give each face one flat colour: the block's colour,
darkened on the sides as Minecraft does, with a small per-block jitter so that neighbouring
blocks of one kind stay distinguishable.

Display coordinates: voxel (x, y, z) (x east, y south, z up) fills the unit cube whose lowest
corner is (x, -y - 1, z). Flipping y keeps north "up" on screen in a right-handed, z-up scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxelhome.blocks import AIR, COLORS
from web.glb import colored_mesh, unlit_glb

# The six face directions in display space: normal, and the two edge vectors u, v of the quad
# with u x v = normal, so the corners 0, u, u+v, v run counter-clockwise seen from outside.
_NORMALS = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
_U = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 1], [1, 0, 0], [1, 0, 0], [0, 1, 0]])
_V = np.array([[0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0]])
# The voxel-grid neighbour each display direction faces (display +Y is voxel -y).
_NEIGHBOUR = np.array([[1, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]])
# Minecraft's fixed face brightness: top 1.0, north/south 0.8, east/west 0.6, bottom 0.5.
FACE_SHADE = np.array([0.62, 0.62, 0.8, 0.8, 1.0, 0.5])
JITTER = 0.06  # relative brightness variation between blocks


@dataclass(frozen=True)
class VoxelMesh:
    """Exposed faces of a voxel grid as triangles.

    Attributes:
        vertices: float32 (4F, 3) display-space positions, four unshared corners per face.
        faces: uint32 (2F, 3) triangles, counter-clockwise seen from outside.
        colors: uint8 (4F, 3) per-vertex colours (equal on a face's four corners).
        face_voxels: int64 (F, 3) the voxel (x, y, z) each quad belongs to.
        face_dirs: int64 (F,) the quad's direction, an index into the six normals.
    """

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    face_voxels: np.ndarray
    face_dirs: np.ndarray

    @property
    def n_quads(self) -> int:
        return len(self.face_dirs)

    @property
    def n_triangles(self) -> int:
        return len(self.faces)

    @property
    def normals(self) -> np.ndarray:
        """(2F, 3) outward unit normal of each triangle."""
        return np.repeat(_NORMALS[self.face_dirs], 2, axis=0).astype(np.float32)


def exposed_faces(voxels: np.ndarray, bottom: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The (voxel, direction) pairs of every solid voxel face that touches air.

    Outside the grid counts as air. Downward faces of the lowest level are left out unless
    `bottom` is set: nobody looks at a house from below its floor.

    Args:
        voxels: (W, D, H) block ids, 0 = air.
        bottom: keep the floor's underside.

    Returns:
        (F, 3) voxel coordinates and (F,) direction indices, direction-major.
    """
    solid = np.asarray(voxels) != AIR
    padded = np.pad(solid, 1, constant_values=False)
    W, D, H = solid.shape
    cells, dirs = [], []
    for d, (dx, dy, dz) in enumerate(_NEIGHBOUR):
        neighbour = padded[1 + dx : 1 + dx + W, 1 + dy : 1 + dy + D, 1 + dz : 1 + dz + H]
        exposed = solid & ~neighbour
        if d == 5 and not bottom:
            exposed[:, :, 0] = False
        idx = np.argwhere(exposed)
        cells.append(idx)
        dirs.append(np.full(len(idx), d, dtype=np.int64))
    return np.concatenate(cells), np.concatenate(dirs)


def build_mesh(
    voxels: np.ndarray,
    palette: np.ndarray = COLORS,
    bottom: bool = False,
    jitter: float = JITTER,
) -> VoxelMesh:
    """The exposed-face mesh of `voxels`, coloured from `palette` (block id -> RGB).

    Args:
        voxels: (W, D, H) block ids.
        palette: (n_blocks, 3) uint8 colours.
        bottom: keep the floor's underside.
        jitter: relative brightness variation between blocks (0 for exact block colours).
    """
    cells, dirs = exposed_faces(voxels, bottom)
    n = len(dirs)
    x, y, z = cells[:, 0], cells[:, 1], cells[:, 2]
    origin = np.stack([x, -y - 1, z], axis=1)  # display-space lowest corner of each voxel
    normal = _NORMALS[dirs]
    plane = origin + np.maximum(normal, 0)  # positive faces lie on the far side of the cube
    u, v = _U[dirs], _V[dirs]
    corners = np.stack([plane, plane + u, plane + u + v, plane + v], axis=1)  # (F, 4, 3)
    vertices = corners.reshape(-1, 3).astype(np.float32)

    base = np.arange(n, dtype=np.uint32)[:, None] * 4
    faces = np.concatenate([base + np.array([0, 1, 2], np.uint32), base + np.array([0, 2, 3], np.uint32)], axis=1)
    faces = faces.reshape(-1, 3)

    block = np.asarray(voxels)[x, y, z]
    shade = FACE_SHADE[dirs] * (1.0 + jitter * _hash_noise(x, y, z))
    rgb = np.clip(palette[block].astype(np.float32) * shade[:, None], 0, 255).astype(np.uint8)
    colors = np.repeat(rgb, 4, axis=0)
    return VoxelMesh(vertices, faces, colors, cells.astype(np.int64), dirs)


def _hash_noise(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """A deterministic value in [-1, 1] per voxel (the same block always looks the same)."""
    h = (x.astype(np.uint32) * np.uint32(73856093)) ^ (y.astype(np.uint32) * np.uint32(19349663)) ^ (
        z.astype(np.uint32) * np.uint32(83492791)
    )
    h = (h ^ (h >> np.uint32(13))) * np.uint32(1274126177)
    return (h & np.uint32(0xFFFF)).astype(np.float32) / 32767.5 - 1.0


def to_trimesh(mesh: VoxelMesh):
    """The mesh as a `trimesh.Trimesh` with the page's vertex colours (`web.glb.colored_mesh`)."""
    return colored_mesh(mesh.vertices, mesh.faces, mesh.colors)


def to_glb(mesh: VoxelMesh) -> bytes:
    """The mesh as an unlit binary glTF, exported by trimesh (see `web.glb`)."""
    return unlit_glb(to_trimesh(mesh))
