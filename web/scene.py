"""The 3D scene: the house, the agent and what SEAPoT reports, drawn as viser scene nodes.

`HouseScene` draws only what it is told: the world's edits (through a world listener) and the
agent's events (through an `EventBus` subscription). It keeps what it was told in plain arrays
and pushes the parts that changed to viser on `flush()`, so an agent stepping hundreds of times
a second sends one agent pose and one trail per frame, not per step. Rare, important events
(a change detected, a sub-space extracted) are drawn at once.

Scene paths are stable, for the browser tests and for anyone poking at the page:

| path | what |
|---|---|
| `/house/mesh` | the voxel house, exposed faces only (`web.mesh`) |
| `/landmarks/<name>/label`, `/tile` | task landmarks (one per cell, the label naming all on it) |
| `/agent` (`/body`, `/head`, `/heading`, `/item`) | the agent, turned to its heading |
| `/item` | the task's item where it lies |
| `/trail` | the agent's recent path, fading |
| `/seapot/change` | the cell and heading where a change was detected (red) |
| `/seapot/closure` | the n-step closure's cells (translucent blue) |
| `/seapot/frontier` | frontier states / local goals (green, brighter = higher potential) |
| `/seapot/local_policy` | the sub-space policy's arrows while it is in use |
| `/seapot/closure_outline`, `/seapot/change_beacon` | the closure's outline and a red post at the change, above the walls |
| `/agent_view` | optional: the egocentric grid the agent observes (translucent white) |
| `/ghost` | the side-by-side agent (R-MAX without transfer), translucent grey |
| `/layers/source_policy`, `/layers/value` | optional: source policy arrows, value heat-map |

Optional layers read what an agent carries of its source task: `source_policy` (S,) actions
and `source_value` (S,) values (see `source_arrays`). Agents without them show no such layer.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from seapot.events import (
    ChangeDetected,
    EpisodeEnded,
    Event,
    LocalPolicySolved,
    PolicyComposed,
    StepTaken,
    SubspaceExtracted,
)
from voxelhome.blocks import COLORS
from voxelhome.world import HEADING_DX, HEADING_DY
from web.mesh import build_mesh, to_glb
from web.shapes import Shape, boxes, flat_arrows, merge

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


@dataclass
class SeapotState:
    """What the agent last reported about its sub-space, in drawable form."""

    change: tuple[int, int, int, float] | None = None  # x, y, heading, probability
    closure_cells: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    frontier: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))  # x, y, heading
    frontier_shade: np.ndarray = field(default_factory=lambda: np.zeros(0))  # 0..1
    local_policy: tuple[tuple[int, int], ...] = ()
    policy_in_use: bool = False
    subspace_id: int | None = None


class HouseScene:
    """Draws one env's world and one agent's events into a viser server's scene.

    Args:
        server: the `viser.ViserServer`.
        trail_length: how many recent cells the trail shows.
    """

    def __init__(self, server, trail_length: int = 40) -> None:
        self.server = server
        self.toggles = LayerToggles()
        self.trail_length = trail_length
        self._lock = threading.RLock()
        self._env = None
        self._agent = None
        self._unsubscribe: list = []
        self._handles: dict[str, object] = {}
        self.drawn: dict[str, dict] = {}  # what each layer node shows, for tests and tools
        self._trail: deque[tuple[int, int]] = deque(maxlen=trail_length)
        self._pose: tuple[int, int, int, int, int] | None = None  # x, y, heading, p, d
        self._pose_dirty = self._trail_dirty = False
        self._view_dirty = False
        self._ghost_pose: tuple[int, int, int] | None = None
        self._task_vars: tuple[int, int] | None = None
        self.seapot = SeapotState()
        self.last_mesh_ms = 0.0
        self.last_mesh_triangles = 0
        self.mesh_builds = 0

    # -- binding ---------------------------------------------------------------------------
    @property
    def env(self):
        return self._env

    def bind(self, env, bus, agent=None) -> None:
        """Draw `env`'s world and follow its edits and `bus`'s events (dropping any previous)."""
        with self._lock:
            self.unbind()
            self._env = env.unwrapped
            self._agent = agent
            self._unsubscribe = [self._env.world.add_listener(self._on_edit), bus.subscribe(self.on_event)]
            self._trail.clear()
            self._pose = None
            self._ghost_pose = None
            self._task_vars = None
            self.seapot = SeapotState()
            for name in ("/seapot", "/layers", "/landmarks", "/item", "/trail", "/agent", "/agent_view", "/ghost"):
                self._remove_prefix(name)
        self.rebuild_house()  # outside the scene lock: it takes the world's lock first
        with self._lock:
            self._draw_landmarks()
            self._draw_agent_nodes()
            self._draw_seapot()

    def unbind(self) -> None:
        with self._lock:
            for off in self._unsubscribe:
                off()
            self._unsubscribe = []

    # -- the house -------------------------------------------------------------------------
    def rebuild_house(self) -> float:
        """Rebuild and send the house mesh; returns the mesh build time in ms (numpy + GLB)."""
        world = self._env.world
        t0 = time.perf_counter()
        with world.lock:  # the world before the scene: the stepping thread takes them in that order
            voxels = world.voxels.copy()
        mesh = build_mesh(voxels)
        glb = to_glb(mesh)
        ms = (time.perf_counter() - t0) * 1e3
        with self._lock:
            self.last_mesh_ms = ms
            self.mesh_builds += 1
            self.last_mesh_triangles = mesh.n_triangles
            handle = self._handles.get("/house/mesh")
            if handle is None:
                self._handles["/house/mesh"] = self.server.scene.add_glb("/house/mesh", glb, cast_shadow=False)
            else:  # update in place: re-adding the node would unmount it on every page for a moment
                handle.glb_data = glb
        return ms

    def _on_edit(self, edit) -> None:
        self.rebuild_house()

    def _draw_landmarks(self) -> None:
        # Landmarks sharing a cell (a Malmo mission's start on its cobblestone marker) get one
        # tile and one label naming them all, under the first one's name, not labels on top of
        # each other.
        by_cell: dict[tuple[int, int], list[str]] = {}
        for name, cell in self._env.world.landmarks.items():
            by_cell.setdefault(tuple(cell), []).append(name)
        for (x, y), names in by_cell.items():
            (cx, cy), = cell_center([(x, y)])
            base = f"/landmarks/{names[0]}"
            self._add_shape(f"{base}/tile", boxes([(cx, cy, FLOOR_TOP + 0.015)], (0.9, 0.9, 0.03), LANDMARK_COLOR))
            self._handles[f"{base}/label"] = self.server.scene.add_label(
                f"{base}/label", " / ".join(n.replace("_", " ") for n in names), position=(cx, cy, FLOOR_TOP + 2.4),
                anchor="bottom-center", visible=self.toggles.labels)

    # -- the agent -------------------------------------------------------------------------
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

    # -- events ----------------------------------------------------------------------------
    def on_event(self, event: Event) -> None:
        """Take in one agent event (an `EventBus` listener)."""
        with self._lock:
            if isinstance(event, StepTaken):
                self.show_state(event.next_state)
                in_use = event.mode == "local"
                if in_use != self.seapot.policy_in_use:
                    self.seapot.policy_in_use = in_use
                    self._draw_local_policy()
            elif isinstance(event, EpisodeEnded):
                self._trail.clear()
                self._trail_dirty = True
            elif isinstance(event, ChangeDetected):
                (x, y), = self._env.state_cells([event.state])
                heading = int(self._env.decode(int(event.state))[1])
                self.seapot.change = (int(x), int(y), heading, float(event.probability))
                self._draw_change()
            elif isinstance(event, SubspaceExtracted):
                self._take_subspace(event)
                self._draw_seapot()
            elif isinstance(event, LocalPolicySolved):
                self.seapot.local_policy = tuple(event.policy)  # the latest solved one (it may resume an older)
                self._draw_local_policy()
            elif isinstance(event, PolicyComposed):
                self.seapot.policy_in_use = True
                self._draw_local_policy()

    def _take_subspace(self, ev: SubspaceExtracted) -> None:
        env = self._env
        closure = np.asarray(ev.closure, dtype=np.int64)
        self.seapot.closure_cells = np.unique(env.state_cells(closure), axis=0) if closure.size else np.zeros((0, 2), np.int64)
        frontier = np.asarray(ev.frontier, dtype=np.int64)
        goals = np.asarray(ev.local_goals, dtype=np.int64)
        pot = np.asarray(ev.potentials, dtype=np.float64)
        states = np.unique(np.concatenate([frontier, goals]))
        shade = np.zeros(len(states))
        if goals.size and pot.size == goals.size:
            lo, hi = float(pot.min()), float(pot.max())
            scaled = (pot - lo) / (hi - lo) if hi > lo else np.ones_like(pot)
            idx = np.searchsorted(states, goals)
            np.maximum.at(shade, idx, 0.25 + 0.75 * scaled)
        if states.size:
            cells = env.state_cells(states)
            headings = np.asarray(env.decode(states)[1], dtype=np.int64)
            key = np.concatenate([cells, headings[:, None]], axis=1)
            uniq, inv = np.unique(key, axis=0, return_inverse=True)
            best = np.zeros(len(uniq))
            np.maximum.at(best, inv.reshape(-1), shade)
            self.seapot.frontier, self.seapot.frontier_shade = uniq, best
        else:
            self.seapot.frontier, self.seapot.frontier_shade = np.zeros((0, 3), np.int64), np.zeros(0)
        self.seapot.local_policy = ()
        self.seapot.policy_in_use = False
        self.seapot.subspace_id = ev.subspace_id

    # -- SEAPoT layers ---------------------------------------------------------------------
    def _draw_seapot(self) -> None:
        self._draw_change()
        self._draw_closure()
        self._draw_frontier()
        self._draw_local_policy()

    def _draw_change(self) -> None:
        self._remove_prefix("/seapot/change_beacon")
        self._remove_prefix("/seapot/change")
        ch = self.seapot.change
        if ch is None or not self.toggles.subspace:
            return
        x, y, heading, _ = ch
        (cx, cy), = cell_center([(x, y)])
        (hx, hy), = heading_vector([heading])
        tile = boxes([(0.0, 0.0, 0.0)], (1.0, 1.0, 0.1), CHANGE_COLOR, shade=False)
        beam = flat_arrows([(0.0, 0.0, 0.07)], [(0.9 * hx, 0.9 * hy, 0.07)], CHANGE_COLOR, width=0.14,
                           head_width=0.4, head_length=0.3)
        self._add_shape("/seapot/change", merge(tile, beam), position=(cx, cy, FLOOR_TOP + 0.06),
                        double_sided=True, cells=np.array([[x, y]]), headings=np.array([heading]))
        # A red post from the floor to above the walls, topped by a red tile: seen over any wall.
        top = self.above_walls()
        post = boxes([(0.0, 0.0, (FLOOR_TOP + top) / 2), (0.0, 0.0, top + 0.05)],
                     [(0.16, 0.16, top - FLOOR_TOP), (0.7, 0.7, 0.1)], CHANGE_COLOR, shade=False)
        self._add_shape("/seapot/change_beacon", post, position=(cx, cy, 0.0), cells=np.array([[x, y]]), top=top)

    def _draw_closure(self) -> None:
        self._remove_prefix("/seapot/closure_outline")
        self._remove_prefix("/seapot/closure")
        cells = self.seapot.closure_cells
        if not len(cells) or not self.toggles.subspace:
            return
        pts = cell_center(cells)
        pos = np.concatenate([pts, np.full((len(pts), 1), FLOOR_TOP + 0.03)], axis=1)
        self._add_shape("/seapot/closure", boxes(pos, TILE, CLOSURE_COLOR, shade=False), opacity=CLOSURE_OPACITY,
                        cells=cells)
        # The same cells outlined above the walls, so the closure shows from any angle.
        segs = outline_segments(cells, self.above_walls())
        self._handles["/seapot/closure_outline"] = self.server.scene.add_line_segments(
            "/seapot/closure_outline", segs, np.broadcast_to(np.array(CLOSURE_COLOR, np.uint8), segs.shape),
            thickness=0.1)
        self.drawn["/seapot/closure_outline"] = {"segments": segs}

    def above_walls(self) -> float:
        """A display height just above the house's tallest block."""
        solid = np.flatnonzero((self._env.world.voxels != 0).any(axis=(0, 1)))
        return float(solid.max() + 1 if solid.size else 1) + 0.08

    def _draw_frontier(self) -> None:
        self._remove_prefix("/seapot/frontier")
        fr = self.seapot.frontier
        if not len(fr) or not self.toggles.subspace:
            return
        pts = cell_center(fr[:, :2]) + 0.28 * heading_vector(fr[:, 2])
        pos = np.concatenate([pts, np.full((len(pts), 1), FLOOR_TOP + 0.25)], axis=1)
        shade = self.seapot.frontier_shade[:, None]
        cols = (FRONTIER_LOW + (FRONTIER_HIGH - FRONTIER_LOW) * shade).astype(np.uint8)
        self._add_shape("/seapot/frontier", boxes(pos, MARK, cols), cells=fr[:, :2], headings=fr[:, 2], colors=cols)

    def _draw_local_policy(self) -> None:
        self._remove_prefix("/seapot/local_policy")
        pairs = self.seapot.local_policy
        if not pairs or not self.seapot.policy_in_use or not self.toggles.subspace:
            return
        states = np.array([s for s, _ in pairs], np.int64)
        actions = np.array([a for _, a in pairs], np.int64)
        if self._task_vars is not None:
            _, _, p, d = self._env.decode(states)
            keep = (p == self._task_vars[0]) & (d == self._task_vars[1])
            states, actions = states[keep], actions[keep]
        segs = self._policy_arrows(states, actions, FLOOR_TOP + 0.35)
        if len(segs):
            self._add_shape("/seapot/local_policy", flat_arrows(segs[:, 0], segs[:, 1], LOCAL_POLICY_COLOR),
                            double_sided=True, arrows=segs)

    def _policy_arrows(self, states: np.ndarray, actions: np.ndarray, z: float) -> np.ndarray:
        """(N, 2, 3) arrows: forward moves point along the heading, turns show the new heading."""
        if not len(states):
            return np.zeros((0, 2, 3))
        cells = self._env.state_cells(states)
        heading = np.asarray(self._env.decode(states)[1], dtype=np.int64)
        move = actions == FORWARD
        turn = (actions == 1) | (actions == 2)
        new_heading = np.where(actions == 1, (heading - 1) % 4, (heading + 1) % 4)
        direction = np.where(move[:, None], heading_vector(heading), heading_vector(new_heading))
        length = np.where(move, 0.42, 0.22)[:, None]
        keep = move | turn
        start = cell_center(cells)
        end = start + length * direction
        a = np.concatenate([start, np.full((len(start), 1), z)], axis=1)
        b = np.concatenate([end, np.full((len(end), 1), z)], axis=1)
        return np.stack([a, b], axis=1)[keep]

    # -- optional layers -------------------------------------------------------------------
    def _draw_optional_layers(self) -> None:
        self._remove_prefix("/layers")
        if self._task_vars is None or self._agent is None:
            return
        p, d = self._task_vars
        env = self._env
        W, D = env.world.width, env.world.depth
        cells = np.arange(W * D)
        xy = np.stack([cells % W, cells // W], axis=1)
        per_heading = env.encode(np.repeat(cells, 4), np.tile(np.arange(4), len(cells)), p, d).reshape(-1, 4)
        free = ~env.world.blocked[xy[:, 0], xy[:, 1]]
        policy, value = source_arrays(self._agent)
        if self.toggles.source_policy and policy is not None:
            states = per_heading[free].reshape(-1)
            actions = np.asarray(policy)[states]
            forward = actions == FORWARD
            segs = self._policy_arrows(states[forward], actions[forward], FLOOR_TOP + 0.2)
            if len(segs):
                self._add_shape("/layers/source_policy", flat_arrows(segs[:, 0], segs[:, 1], SOURCE_POLICY_COLOR,
                                                                     width=0.08, head_width=0.24, head_length=0.16),
                                double_sided=True, arrows=segs)
        if self.toggles.value and value is not None:
            v = np.asarray(value)[per_heading[free]].max(axis=1)
            lo, hi = float(v.min()), float(v.max())
            t = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
            pts = cell_center(xy[free])
            pos = np.concatenate([pts, np.full((len(pts), 1), FLOOR_TOP + 0.01)], axis=1)
            self._add_shape("/layers/value", boxes(pos, TILE, _heat(t), shade=False), opacity=0.8,
                            cells=xy[free], values=v)

    def set_toggles(self, **changes: bool) -> None:
        """Switch layers on or off (see `LayerToggles`) and redraw what they affect."""
        with self._lock:
            for k, v in changes.items():
                if not hasattr(self.toggles, k):
                    raise AttributeError(f"no layer {k!r}; layers: {', '.join(LayerToggles.__dataclass_fields__)}")
                setattr(self.toggles, k, bool(v))
            if self._env is None:
                return
            self._draw_seapot()
            self._draw_optional_layers()
            for name in self._env.world.landmarks:
                h = self._handles.get(f"/landmarks/{name}/label")
                if h is not None:
                    h.visible = self.toggles.labels
            self._trail_dirty = self._view_dirty = True
            self.flush()  # now, not at the next step: a paused run must see the toggle too

    # -- flushing --------------------------------------------------------------------------
    def flush(self) -> None:
        """Send the agent's pose and trail if they changed since the last flush."""
        with self._lock:
            if self._env is None:
                return
            with self.server.atomic():
                if self._pose_dirty and self._pose is not None:
                    self._push_pose()
                    self._pose_dirty = False
                if self._trail_dirty:
                    self._push_trail()
                    self._trail_dirty = False
                if self._view_dirty:
                    self._push_view()
                    self._view_dirty = False

    def node_names(self) -> list[str]:
        """The scene paths this scene currently draws."""
        with self._lock:
            return sorted(self._handles)

    def _add_shape(self, name: str, shape: Shape, position=(0.0, 0.0, 0.0), visible: bool = True,
                   opacity: float | None = None, double_sided: bool = False, **drawn) -> None:
        self._handles[name] = self.server.scene.add_glb(
            name, shape.glb(opacity=opacity, double_sided=double_sided), position=position, visible=visible,
            cast_shadow=False, receive_shadow=False)
        self.drawn[name] = drawn

    def _remove_prefix(self, prefix: str) -> None:
        names = [n for n in self._handles if n == prefix or n.startswith(prefix + "/")]
        for name in sorted(names, key=len, reverse=True):  # children before their parents
            handle = self._handles.pop(name)
            self.drawn.pop(name, None)
            try:
                handle.remove()
            except Exception:  # a node already removed with its parent
                pass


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


def source_arrays(agent) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The (S,) source policy and value an agent carries, where it has them.

    Looked up as `agent.source_policy` / `agent.source_value` (SEAPoT), then on the agent's
    source knowledge `agent.source`, then `agent.policy` (a plain fixed-policy agent).
    """
    source = getattr(agent, "source", None)
    policy = getattr(agent, "source_policy", None)
    if policy is None:
        policy = getattr(source, "source_policy", getattr(agent, "policy", None))
    value = getattr(agent, "source_value", None)
    if value is None:
        value = getattr(source, "value", None)
    return (None if policy is None else np.asarray(policy)), (None if value is None else np.asarray(value))


def _heat(t: np.ndarray) -> np.ndarray:
    """A dark-blue to yellow colour ramp for values in [0, 1]."""
    stops = np.array([[40, 20, 90], [30, 110, 160], [60, 180, 110], [250, 230, 60]], np.float64)
    x = np.clip(np.asarray(t, np.float64), 0, 1) * (len(stops) - 1)
    i = np.minimum(x.astype(np.int64), len(stops) - 2)
    f = (x - i)[:, None]
    return (stops[i] * (1 - f) + stops[i + 1] * f).astype(np.uint8)
