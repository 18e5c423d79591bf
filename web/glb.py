"""Meshes as binary glTF (GLB) with vertex colours and an unlit material, for the viewer.

Everything solid in the scene is drawn unlit (KHR_materials_unlit), as Minecraft draws blocks:
each face shows its baked colour, the colour times a fixed face brightness (`web.mesh`),
whatever the lights do. Lit materials need an environment map to show side faces at all (with
only the default lights they come out black), the environment map washes colours out, and in
software WebGL it stalls the page for seconds while it is prefiltered; unlit meshes avoid all
three, render fastest, and show exactly the colours asked for, which the browser tests check.

The meshes are `trimesh.Trimesh` objects with per-vertex colours, exported by trimesh's
`export_glb`; its `tree_postprocessor` hook swaps in the one unlit material (trimesh's own
default would be fully metallic) and points every primitive at it. Colours go in as sRGB and
are converted to linear, as glTF's COLOR_0 is, then through the inverse of the page's tone
mapping (`undo_aces`), so that the page shows the sRGB colours given.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh.exchange.gltf import export_glb


def colored_mesh(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray) -> trimesh.Trimesh:
    """A trimesh of triangles with per-vertex sRGB colours, converted for the page (see above).

    No normals: an unlit material never reads them (and they would be a third of the bytes).

    Args:
        vertices: (V, 3) positions.
        faces: (F, 3) vertex indices, counter-clockwise seen from the front.
        colors: (V, 3) uint8 sRGB per-vertex colours.
    """
    rgba = np.empty((len(vertices), 4), np.uint8)
    rgba[:, :3] = np.round(undo_aces(srgb_to_linear(np.asarray(colors).reshape(-1, 3)) / 255.0) * 255.0)
    rgba[:, 3] = 255
    return trimesh.Trimesh(vertices=np.asarray(vertices, np.float32).reshape(-1, 3),
                           faces=np.asarray(faces, np.int64).reshape(-1, 3), vertex_colors=rgba,
                           process=False, validate=False)


def unlit_glb(mesh: trimesh.Trimesh, opacity: float | None = None, double_sided: bool = False) -> bytes:
    """`mesh` as GLB bytes with one unlit material.

    Args:
        mesh: from `colored_mesh`.
        opacity: None for opaque, else alpha-blended with this opacity.
        double_sided: draw back faces too.
    """
    material = {
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0 if opacity is None else float(opacity)],
                                 "metallicFactor": 0.0, "roughnessFactor": 1.0},
        "extensions": {"KHR_materials_unlit": {}},
    }
    if opacity is not None:
        material["alphaMode"] = "BLEND"
    if double_sided:
        material["doubleSided"] = True

    def unlit(tree: dict) -> None:
        tree["materials"] = [material]
        tree["extensionsUsed"] = sorted(set(tree.get("extensionsUsed", [])) | {"KHR_materials_unlit"})
        for m in tree.get("meshes", []):
            for primitive in m["primitives"]:
                primitive["material"] = 0

    return export_glb(trimesh.Scene(mesh), include_normals=False, tree_postprocessor=unlit)


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """uint8 sRGB colours to float linear ones in [0, 255]."""
    c = np.asarray(rgb, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4) * 255.0


# three.js's ACESFilmicToneMapping, which react-three-fiber (viser's renderer) applies to every
# material by default, unlit ones included: c' = OUT @ rrt(IN @ (c / 0.6)).
_ACES_IN = np.array([[0.59719, 0.35458, 0.04823], [0.07600, 0.90834, 0.01566], [0.02840, 0.13383, 0.83777]])
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367], [-0.10208, 1.10813, -0.00605], [-0.00327, -0.07276, 1.07602]])
_RRT_A, _RRT_B, _RRT_C, _RRT_D, _RRT_E = 0.0245786, 0.000090537, 0.983729, 0.4329510, 0.238081


def aces(linear: np.ndarray) -> np.ndarray:
    """The page's tone mapping of linear colours in [0, 1] (for checking `undo_aces`)."""
    v = (np.asarray(linear, np.float64) / 0.6) @ _ACES_IN.T
    v = (v * (v + _RRT_A) - _RRT_B) / (v * (_RRT_C * v + _RRT_D) + _RRT_E)
    return np.clip(v @ _ACES_OUT.T, 0.0, 1.0)


def undo_aces(linear: np.ndarray) -> np.ndarray:
    """Linear colours in [0, 1] that the page's tone mapping turns into `linear`.

    Without this every block would show about 15% lighter and less saturated than its colour.
    Colours tone mapping cannot reach are clipped to the nearest reachable ones.
    """
    y = np.clip(np.asarray(linear, np.float64), 0.0, 0.999) @ np.linalg.inv(_ACES_OUT).T
    y = np.clip(y, 0.0, 0.999 / _RRT_C)
    # Invert the rational fit y = (v^2 + a v - b) / (c v^2 + d v + e): a quadratic in v.
    qa = 1.0 - _RRT_C * y
    qb = _RRT_A - _RRT_D * y
    qc = -(_RRT_B + _RRT_E * y)
    v = (-qb + np.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)
    return np.clip(0.6 * (v @ np.linalg.inv(_ACES_IN).T), 0.0, 1.0)
