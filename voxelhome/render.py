"""Pictures of an environment: a top-down RGB array and a text map."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from voxelhome.blocks import AIR, CHARS, COLORS

if TYPE_CHECKING:
    from voxelhome.env import VoxelHomeEnv

CELL_PX = 16
ARROWS = "^>v<"
AGENT_COLOR = np.array([30, 30, 30], np.uint8)
LANDMARK_COLOR = np.array([250, 220, 60], np.uint8)


def _top_ids(env: VoxelHomeEnv) -> np.ndarray:
    """(W, H) id of the highest non-air block of each column."""
    v = env.world.voxels
    levels = np.where(v != AIR, np.arange(v.shape[2]), -1).max(axis=2)
    return np.take_along_axis(v, np.maximum(levels, 0)[..., None], axis=2)[..., 0]


def top_down(env: VoxelHomeEnv) -> np.ndarray:
    """(H*16, W*16, 3) uint8 picture, north up: blocks, landmarks (yellow rim), item, agent."""
    ids = _top_ids(env).T  # (H, W)
    img = np.repeat(np.repeat(COLORS[ids], CELL_PX, 0), CELL_PX, 1)
    for x, y in env.world.landmarks.values():
        sl = img[y * CELL_PX : (y + 1) * CELL_PX, x * CELL_PX : (x + 1) * CELL_PX]
        sl[:2], sl[-2:], sl[:, :2], sl[:, -2:] = LANDMARK_COLOR, LANDMARK_COLOR, LANDMARK_COLOR, LANDMARK_COLOR
    item = env.item_cell()
    if item is not None and env.item_id is not None:
        x, y = item
        img[y * CELL_PX + 5 : y * CELL_PX + 11, x * CELL_PX + 5 : x * CELL_PX + 11] = COLORS[env.item_id]
    x, y = env.world.xy(env.cell)
    c = CELL_PX // 2
    body = img[y * CELL_PX + 3 : (y + 1) * CELL_PX - 3, x * CELL_PX + 3 : (x + 1) * CELL_PX - 3]
    body[:] = AGENT_COLOR
    nose = {0: (3, c), 1: (c, CELL_PX - 4), 2: (CELL_PX - 4, c), 3: (c, 3)}[env.heading]
    img[y * CELL_PX + nose[0] - 2 : y * CELL_PX + nose[0] + 2, x * CELL_PX + nose[1] - 2 : x * CELL_PX + nose[1] + 2] = (255, 255, 255)
    return img


def ansi(env: VoxelHomeEnv) -> str:
    """A text map: block characters, landmarks as their index, `*` the item, the agent as ^>v<."""
    grid = CHARS[_top_ids(env).T].astype("<U1")
    grid[grid == "_"] = "."
    for i, (x, y) in enumerate(env.world.landmarks.values()):
        grid[y, x] = str(i + 1) if i < 9 else "L"
    item = env.item_cell()
    if item is not None:
        grid[item[1], item[0]] = "*"
    x, y = env.world.xy(env.cell)
    grid[y, x] = ARROWS[env.heading]
    return "\n".join("".join(row) for row in grid) + "\n"
