"""The agent's figures: its body and item, the side-by-side ghost, its trail and its view.

A mixin of `web.scene.HouseScene`, apart from the house and SEAPoT's overlays (`web.overlays`)
because it changes every step: `show_state` only records the pose, and `flush` pushes it. It
draws through the scene's `_handles`, `_add_shape` and `_remove_prefix`, under its `_lock`.
"""

from __future__ import annotations

import numpy as np

from voxelhome.blocks import COLORS
from voxelhome.world import HEADING_DX, HEADING_DY
from web.palette import (
    BODY_COLOR,
    FLOOR_TOP,
    GHOST_COLOR,
    HEAD_COLOR,
    HEADING_COLOR,
    TILE,
    TRAIL_HEAD,
    TRAIL_TAIL,
    VIEW_COLOR,
    cell_center,
    heading_wxyz,
    outline_segments,
)
from web.shapes import boxes, flat_arrows


class AgentFigures:
    """Draws the agent, its item, the ghost, the trail and the agent's view (see `web.scene`)."""

    def _draw_agent_nodes(self) -> None:
        s = self.server.scene
        self._handles["/agent"] = s.add_frame("/agent", show_axes=False, position=(0.5, -0.5, FLOOR_TOP))
        # Agent-local coordinates: the front is +X (the frame turns it to the heading).
        body = boxes([(0.0, 0.0, 0.55), (0.0, 0.0, 1.33), (0.23, 0.0, 1.38)],
                     [(0.45, 0.55, 1.1), (0.45, 0.45, 0.45), (0.02, 0.3, 0.08)],
                     [BODY_COLOR, HEAD_COLOR, (30, 30, 60)])
        self._add_shape("/agent/body", body)
        self._add_shape("/agent/heading", flat_arrows([(0.0, 0.0, 1.6)], [(0.75, 0.0, 1.6)], HEADING_COLOR,
                                                      width=0.12, head_width=0.34, head_length=0.3),
                        double_sided=True)
        item = getattr(self._env, "item_id", None)
        color = tuple(int(c) for c in COLORS[item]) if item is not None else (240, 240, 240)
        self._add_shape("/agent/item", boxes([(0.4, 0.0, 0.75)], (0.3, 0.3, 0.3), color), visible=False)
        self._add_shape("/item", boxes([(0.0, 0.0, 0.16)], (0.32, 0.32, 0.32), color), visible=False)

    def show_state(self, state: int) -> None:
        """Put the agent at `state` (also after a reset, which emits no step event)."""
        with self._lock:
            _, _, p, d = (int(v) for v in self._env.decode(int(state)))
            x, y, heading = self._env.pose(state)
            self._pose = (x, y, int(heading), p, d)
            if not self._trail or self._trail[-1] != (x, y):
                self._trail.append((x, y))
                self._trail_dirty = True
            self._pose_dirty = True
            self._view_dirty = True
            if self._task_vars != (p, d):
                self._task_vars = (p, d)
                self._draw_optional_layers()

    def carrying(self) -> bool:
        """True when the last drawn state has the item in the inventory."""
        if self._pose is None or not self._env.places:
            return False
        return self._pose[3] == self._env.held

    def _push_pose(self) -> None:
        x, y, heading, p, d = self._pose
        (cx, cy), = cell_center([(x, y)])
        agent = self._handles["/agent"]
        agent.position = (cx, cy, FLOOR_TOP)
        agent.wxyz = heading_wxyz(heading)
        carrying = self.carrying()
        self._handles["/agent/item"].visible = carrying
        item = self._handles["/item"]
        if self._env.places and not carrying:
            ix, iy = self._env.world.landmarks[self._env.places[p]]
            (icx, icy), = cell_center([(ix, iy)])
            item.position = (icx, icy, FLOOR_TOP)
            item.visible = True
        else:
            item.visible = False

    def show_ghost(self, env, state: int | None) -> None:
        """Draw the side-by-side agent of `env` at `state` (None: no ghost)."""
        with self._lock:
            if env is None or state is None:
                self._remove_prefix("/ghost")
                self._ghost_pose = None
                return
            x, y, heading = env.pose(state)
            pose = (int(x), int(y), int(heading))
            if "/ghost" not in self._handles:
                s = self.server.scene
                self._handles["/ghost"] = s.add_frame("/ghost", show_axes=False, position=(0.5, -0.5, FLOOR_TOP))
                body = boxes([(0.0, 0.0, 0.55), (0.0, 0.0, 1.33), (0.23, 0.0, 1.38)],
                             [(0.4, 0.5, 1.1), (0.42, 0.42, 0.42), (0.02, 0.3, 0.08)],
                             [GHOST_COLOR, GHOST_COLOR, (60, 60, 70)])
                self._add_shape("/ghost/body", body, opacity=0.55)
            if pose != self._ghost_pose:
                self._ghost_pose = pose
                (cx, cy), = cell_center([pose[:2]])
                handle = self._handles["/ghost"]
                handle.position = (cx, cy, FLOOR_TOP)
                handle.wxyz = heading_wxyz(pose[2])

    def view_cells(self) -> np.ndarray:
        """(k, 2) the cells of the agent's egocentric viewpoint grid that lie inside the house.

        As voxelhome's `viewpoint()`: row 0 is the agent's own row, then rows ahead; columns
        run left to right across the heading.
        """
        if self._pose is None:
            return np.zeros((0, 2), np.int64)
        x0, y0, h = self._pose[:3]
        size = int(getattr(self._env, "view_size", 5))
        half = size // 2
        fx, fy = HEADING_DX[h], HEADING_DY[h]
        rx, ry = HEADING_DX[(h + 1) % 4], HEADING_DY[(h + 1) % 4]
        i, j = np.meshgrid(np.arange(size), np.arange(size) - half, indexing="ij")
        cells = np.stack([x0 + i * fx + j * rx, y0 + i * fy + j * ry], axis=-1).reshape(-1, 2)
        world = self._env.world
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < world.width) & (cells[:, 1] >= 0) & (cells[:, 1] < world.depth)
        return cells[inside]

    def _push_view(self) -> None:
        self._remove_prefix("/agent_view")
        if not self.toggles.agent_view or self._pose is None:
            return
        cells = self.view_cells()
        pts = cell_center(cells)
        pos = np.concatenate([pts, np.full((len(pts), 1), FLOOR_TOP + 0.02)], axis=1)
        self._add_shape("/agent_view", boxes(pos, TILE, VIEW_COLOR, shade=False), opacity=0.45, cells=cells)
        segs = outline_segments(cells, FLOOR_TOP + 0.1)  # and its border, MiniGrid-style
        self._handles["/agent_view/border"] = self.server.scene.add_line_segments(
            "/agent_view/border", segs, np.broadcast_to(np.array(VIEW_COLOR, np.uint8), segs.shape), thickness=0.08)

    def _push_trail(self) -> None:
        self._remove_prefix("/trail")
        if not self.toggles.trail or len(self._trail) < 2:
            return
        pts = cell_center(np.array(self._trail))
        z = np.full((len(pts), 1), FLOOR_TOP + 0.08)
        p3 = np.concatenate([pts, z], axis=1)
        segs = np.stack([p3[:-1], p3[1:]], axis=1)
        age = np.linspace(0.0, 1.0, len(p3))[:, None]  # 0 oldest .. 1 newest
        cols = (TRAIL_TAIL + (TRAIL_HEAD - TRAIL_TAIL) * age).astype(np.uint8)
        seg_cols = np.stack([cols[:-1], cols[1:]], axis=1)
        self._handles["/trail"] = self.server.scene.add_line_segments(
            "/trail", segs, seg_cols, thickness=0.12)
