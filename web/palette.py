"""The scene's colours, sizes and coordinates, and which layers it can show.

Apart from `web.scene` so the legend (`web.legend`), the camera and the panel can name what the
scene draws with, and so the drawing modules (`web.scene`, `web.figures`, `web.overlays`) share
one display-space convention: voxel cell (x, y) is centred at (x + 0.5, -y - 0.5), z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxelhome.world import HEADING_DX, HEADING_DY

FLOOR_TOP = 1.0  # display z of the floor's top face (level 0 fills z in [0, 1])
CHANGE_COLOR = (230, 25, 25)
CLOSURE_COLOR = (30, 100, 255)
FRONTIER_LOW = np.array([20, 110, 35], np.float64)
FRONTIER_HIGH = np.array([110, 255, 90], np.float64)
LOCAL_POLICY_COLOR = (255, 255, 255)
SOURCE_POLICY_COLOR = (250, 210, 40)
TRAIL_HEAD = np.array([255, 225, 0], np.float64)
TRAIL_TAIL = np.array([162, 130, 78], np.float64)  # the planks' colour: the trail fades into the floor
LANDMARK_COLOR = (250, 215, 60)
BODY_COLOR = (0, 160, 170)
HEAD_COLOR = (205, 150, 110)
HEADING_COLOR = (255, 240, 60)
GHOST_COLOR = (150, 150, 160)
VIEW_COLOR = (255, 255, 255)
FORWARD = 0  # voxelhome.Actions.FORWARD; turns are 1 (left) and 2 (right)


def cell_center(cells: np.ndarray) -> np.ndarray:
    """(k, 2) voxel cells (x, y) to (k, 2) display-space (X, Y) centres."""
    c = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    return np.stack([c[:, 0] + 0.5, -c[:, 1] - 0.5], axis=1)


def heading_vector(headings: np.ndarray) -> np.ndarray:
    """(k,) headings (0 north .. 3 west) to (k, 2) display-space unit vectors."""
    h = np.asarray(headings, dtype=np.int64).reshape(-1)
    return np.stack([np.asarray(HEADING_DX)[h], -np.asarray(HEADING_DY)[h]], axis=1).astype(np.float64)


def heading_wxyz(heading: int) -> tuple[float, float, float, float]:
    """The rotation about +Z that turns local +X (the agent's front) to `heading`."""
    angle = (1 - int(heading)) * np.pi / 2  # east 0, north +90 degrees, west 180, south -90
    return (float(np.cos(angle / 2)), 0.0, 0.0, float(np.sin(angle / 2)))


TILE = (0.96, 0.96, 0.05)
MARK = (0.22, 0.22, 0.22)
GOAL_POST = (0.34, 0.34, 0.6)  # a local goal's mark: bigger than the frontier's, framed in black
GOAL_FRAME = (0.46, 0.46, 0.56)
LOCAL_GOAL_COLOR = (190, 255, 0)
CLOSURE_OPACITY = 0.55


@dataclass
class LayerToggles:
    """Which optional parts of the scene are drawn."""

    subspace: bool = True
    agent_view: bool = False
    trail: bool = True
    labels: bool = True
    source_policy: bool = False
    value: bool = False


LAYER_LABELS = {
    "subspace": "Sub-space: detected change, closure, frontier",
    "agent_view": "Agent's view (the egocentric grid it observes)",
    "trail": "Trail",
    "labels": "Landmark labels",
    "source_policy": "Source policy arrows",
    "value": "Source value heat-map",
}



def outline_segments(cells: np.ndarray, z: float) -> np.ndarray:
    """(k, 2, 3) display-space edges of the union of `cells` (x, y) at height z: each cell side
    whose neighbour is not in the set."""
    cells = np.asarray(cells, np.int64).reshape(-1, 2)
    have = {tuple(c) for c in cells.tolist()}
    segs = []
    # (neighbour offset, the side's two corners in voxel coordinates relative to the cell)
    sides = (((0, -1), (0, 0), (1, 0)), ((0, 1), (0, 1), (1, 1)), ((-1, 0), (0, 0), (0, 1)), ((1, 0), (1, 0), (1, 1)))
    for x, y in have:
        for (dx, dy), a, b in sides:
            if (x + dx, y + dy) not in have:
                segs.append([(x + a[0], -(y + a[1]), z), (x + b[0], -(y + b[1]), z)])
    return np.asarray(segs, np.float64).reshape(-1, 2, 3)



def heat(t: np.ndarray) -> np.ndarray:
    """A dark-blue to yellow colour ramp for values in [0, 1]."""
    stops = np.array([[40, 20, 90], [30, 110, 160], [60, 180, 110], [250, 230, 60]], np.float64)
    x = np.clip(np.asarray(t, np.float64), 0, 1) * (len(stops) - 1)
    i = np.minimum(x.astype(np.int64), len(stops) - 2)
    f = (x - i)[:, None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)
