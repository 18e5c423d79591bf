"""The camera: where it frames the house (perspective or top-down) and following the agent.

Split out of `web.app` so the camera's maths (pure: a pose from the house's size) and its
state (top-down or not, follow or not, where the followed agent was) live apart from the run.
viser keeps a camera per page: framing moves every open page's camera and the one new pages
open with; following shifts every page's camera by the agent's move, so a person's own zoom
and angle are kept.
"""

from __future__ import annotations

import contextlib

import numpy as np

from web.scene import cell_center


def camera_pose(world, top_down: bool = False) -> dict:
    """Where the camera goes to frame `world`'s house: position, look_at, up, fov (radians)."""
    W, D = world.width, world.depth
    cx, cy = W / 2, -D / 2
    size = max(W, D)
    if top_down:  # straight down, north up (a hair south of vertical keeps the orbit defined)
        return {"position": (cx + 0.2 * size, cy - 0.02 * size, 1.45 * size + 4),
                "look_at": (cx + 0.2 * size, cy, 0.5),
                "up": (0.0, 0.0, 1.0), "fov": 55.0 * np.pi / 180.0}
    # The control panel covers the right of the page: look a little right of the centre.
    return {"position": (cx, cy - 0.95 * size - 1, 1.25 * size + 3), "look_at": (cx + 0.2 * size, cy, 0.5),
            "up": (0.0, 0.0, 1.0), "fov": 55.0 * np.pi / 180.0}


def place_camera(client, pose: dict) -> None:
    """Move one page's camera to `pose` (a page that has not reported its camera yet is skipped)."""
    with contextlib.suppress(Exception):
        with client.atomic():
            cam = client.camera
            cam.up_direction = pose["up"]
            cam.position = pose["position"]
            cam.look_at = pose["look_at"]
            cam.fov = pose["fov"]


class Camera:
    """The cameras of `app`'s pages, framing its current run's house (see `ViewerApp`)."""

    def __init__(self, app, top_down: bool = False, follow: bool = False) -> None:
        self.app = app
        self.top_down = top_down
        self.follow = follow
        self._followed: tuple[float, float] | None = None  # the agent's cell centre the cameras last moved to

    def pose(self, top_down: bool | None = None) -> dict:
        """Where the camera goes to frame the house: position, look_at, up, fov (radians).

        Top-down as set unless `top_down` says (`camera_pose` for the current house).
        """
        return camera_pose(self.app.env.unwrapped.world, self.top_down if top_down is None else top_down)

    def frame(self) -> None:
        """Frame the house for pages that open from now on and for every open page."""
        pose = self.pose()
        cam = self.app.server.initial_camera
        cam.look_at = pose["look_at"]
        cam.position = pose["position"]
        cam.up = pose["up"]
        cam.fov = pose["fov"]
        for client in list(self.app.server.get_clients().values()):
            place_camera(client, pose)
        self._followed = None

    def refollow(self) -> None:
        """Follow from scratch: the next `follow_agent` brings every camera to the agent."""
        self._followed = None

    def follow_agent(self) -> None:
        """Camera follow: shift every page's camera by the agent's move since the last time."""
        if not self.follow or self.app.driver is None:
            return
        x, y, _ = self.app.agent_pose()
        (cx, cy), = cell_center([(x, y)])
        clients = list(self.app.server.get_clients().values())
        if self._followed is None:
            pose = self.pose()
            look = np.array(pose["look_at"], np.float64)
            offset = np.array(pose["position"]) - look
            pose = {**pose, "look_at": (cx, cy, 1.0), "position": tuple(np.array((cx, cy, 1.0)) + offset * 0.6)}
            for client in clients:
                place_camera(client, pose)
        elif self._followed != (cx, cy):
            dx, dy = cx - self._followed[0], cy - self._followed[1]
            for client in clients:
                with contextlib.suppress(Exception):
                    cam = client.camera
                    look = np.asarray(cam.look_at) + (dx, dy, 0.0)
                    cam.position = np.asarray(cam.position) + (dx, dy, 0.0)  # moves look_at along
                    cam.look_at = look
        self._followed = (cx, cy)
