"""SEAPoT's overlays: the detected change, the closure, the frontier, the policies and values.

A mixin of `web.scene.HouseScene`, apart from the house and the agent (`web.figures`) because it
draws what SEAPoT reports, not what the world is: it takes the agent's events (`on_event`) into a
`SeapotState` and redraws a layer when its part changes. It draws through the scene's
`_handles`, `_add_shape` and `_remove_prefix`, under its `_lock`.
"""

from __future__ import annotations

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
from web.palette import (
    CHANGE_COLOR,
    CLOSURE_COLOR,
    CLOSURE_OPACITY,
    FLOOR_TOP,
    FORWARD,
    FRONTIER_HIGH,
    FRONTIER_LOW,
    GOAL_FRAME,
    GOAL_POST,
    LOCAL_GOAL_COLOR,
    LOCAL_POLICY_COLOR,
    MARK,
    SOURCE_POLICY_COLOR,
    TILE,
    cell_center,
    heading_vector,
    heat,
    outline_segments,
)
from web.shapes import boxes, flat_arrows, merge

FADED = 0.35  # the closure's opacity, as a share of CLOSURE_OPACITY, once its policy is composed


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
    composed: bool = False  # its local policy is composed into the agent's: the closure fades
    goals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))  # best local goals: x, y, heading


class SeapotOverlays:
    """Takes the agent's events in and draws SEAPoT's layers and the optional ones (see `web.scene`)."""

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
                if not self.seapot.composed:
                    self.seapot.composed = True
                    self._draw_closure()
                    self._draw_frontier()

    def change_undone(self, x: int, y: int) -> bool:
        """The visitor took away what stood at (x, y): if it is what the detected change saw (on
        the change's line of sight, or at the edge of its closure), the change is undone and
        SEAPoT's layers for it go. Returns whether they went."""
        with self._lock:
            ch = self.seapot.change
            if ch is None:
                return False
            cx, cy, heading, _ = ch
            (hx, hy), = heading_vector([heading])
            sight = {(cx + k * int(round(hx)), cy - k * int(round(hy))) for k in range(0, 12)}  # display y is -y
            near = any(abs(int(a) - x) <= 1 and abs(int(b) - y) <= 1 for a, b in self.seapot.closure_cells)
            if (x, y) not in sight and not near:
                return False
            self.seapot = SeapotState()
            self._draw_seapot()
            return True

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
        if goals.size:  # the best local goals (highest potential), where the agent is drawn to
            best = goals[pot >= pot.max() - 1e-9] if pot.size == goals.size else goals[:1]
            gcells = env.state_cells(best)
            gheads = np.asarray(env.decode(best)[1], dtype=np.int64)
            self.seapot.goals = np.unique(np.concatenate([gcells, gheads[:, None]], axis=1), axis=0)
        else:
            self.seapot.goals = np.zeros((0, 3), np.int64)
        self.seapot.local_policy = ()
        self.seapot.policy_in_use = False
        self.seapot.composed = False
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
        faded = self.seapot.composed
        self._add_shape("/seapot/closure", boxes(pos, TILE, CLOSURE_COLOR, shade=False),
                        opacity=CLOSURE_OPACITY * (FADED if faded else 1.0), cells=cells, faded=faded)
        if faded:  # its local policy is in the agent's now: the tint stays, faint, the outline goes
            return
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
        self._remove_prefix("/seapot/local_goals")
        self._remove_prefix("/seapot/frontier")
        fr = self.seapot.frontier
        if not len(fr) or not self.toggles.subspace or self.seapot.composed:
            return
        goals = self.seapot.goals
        if len(goals):  # the best local goals stand apart from the other frontier marks
            gp = cell_center(goals[:, :2]) + 0.28 * heading_vector(goals[:, 2])
            gpos = np.concatenate([gp, np.full((len(gp), 1), FLOOR_TOP + 0.45)], axis=1)
            mark = merge(boxes(gpos, GOAL_FRAME, (0, 0, 0), shade=False), boxes(gpos, GOAL_POST, LOCAL_GOAL_COLOR))
            self._add_shape("/seapot/local_goals", mark, cells=goals[:, :2], headings=goals[:, 2])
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
            self._add_shape("/layers/value", boxes(pos, TILE, heat(t), shade=False), opacity=0.8,
                            cells=xy[free], values=v)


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

