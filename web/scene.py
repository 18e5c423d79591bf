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

`HouseScene` is split by concern: this module binds it to an env and draws the house and its
landmarks; `web.figures` the agent, ghost, trail and view; `web.overlays` SEAPoT's layers;
`web.palette` the colours and coordinates. The names other modules import stay importable here.
"""

from __future__ import annotations

import threading
import time
from collections import deque

from web.figures import AgentFigures
from web.mesh import build_mesh, to_glb
from web.overlays import SeapotOverlays, SeapotState, source_arrays
from web.palette import (  # noqa: F401 (re-exported: web.scene names what the scene draws with)
    BODY_COLOR,
    CHANGE_COLOR,
    CLOSURE_COLOR,
    FLOOR_TOP,
    FRONTIER_HIGH,
    FRONTIER_LOW,
    LANDMARK_COLOR,
    LAYER_LABELS,
    SOURCE_POLICY_COLOR,
    TRAIL_HEAD,
    TRAIL_TAIL,
    LayerToggles,
    cell_center,
    heading_vector,
    heading_wxyz,
    outline_segments,
)
from web.shapes import Shape, boxes


class HouseScene(AgentFigures, SeapotOverlays):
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
            for name in ("/seapot", "/layers", "/landmarks", "/axes", "/item", "/trail", "/agent", "/agent_view", "/ghost"):
                self._remove_prefix(name)
        self.rebuild_house()  # outside the scene lock: it takes the world's lock first
        with self._lock:
            self._draw_landmarks()
            self._draw_axes()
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

    def _draw_axes(self) -> None:
        """Cell coordinates along the house's north and west edges, so a cell the log names
        ("(4, 6) is blocked") can be found (viser reports clicks, not the pointer's hover). The
        numbers sit just inside the edges: the opening view fills the page, so outside them
        they would be off it."""
        world = self._env.world
        for x in range(world.width):
            (cx, _), = cell_center([(x, 0)])
            self._handles[f"/axes/x{x}"] = self.server.scene.add_label(
                f"/axes/x{x}", f"x {x}" if x == 0 else str(x), position=(cx, -0.02, FLOOR_TOP),
                anchor="top-center", visible=self.toggles.labels)
        for y in range(world.depth):
            (_, cy), = cell_center([(0, y)])
            self._handles[f"/axes/y{y}"] = self.server.scene.add_label(
                f"/axes/y{y}", f"y {y}" if y == 0 else str(y), position=(0.02, cy, FLOOR_TOP),
                anchor="center-left", visible=self.toggles.labels)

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
            labels = [f"/landmarks/{name}/label" for name in self._env.world.landmarks]
            for name in labels + [n for n in self._handles if n.startswith("/axes/")]:
                h = self._handles.get(name)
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
