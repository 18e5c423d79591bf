"""The camera: where it frames the house (top-down or tilted) and following the agent.

Split out of `web.app` so the camera's maths (pure: a pose from the house's and the page's
size) and its state (top-down or not, follow or not, where the followed agent was) live apart
from the run. viser keeps a camera per page: framing moves every open page's camera and the
one new pages open with; following shifts every page's camera by the agent's move, so a
person's own zoom and angle are kept.

The opening view is top-down and as near orthographic as viser 1.1's perspective-only camera
allows: a narrow field of view (`TOP_DOWN_FOV`) from high above, so a 2-block wall leans over
its neighbour by a few hundredths of a cell and the centre of every floor cell (every doorway)
can be clicked. It is centred in the part of the page the control panel leaves free
(`PANEL_PX`) and fills it.
"""

from __future__ import annotations

import contextlib

import numpy as np

from web.scene import cell_center

TOP_DOWN_FOV = 6.0  # degrees: narrow, so the view is all but orthographic
TILTED_FOV = 55.0
PANEL_PX = 340  # viser's floating control panel ("medium") and its margin, on the page's right
DEFAULT_PAGE = (1280, 720)  # a page that has not said its size yet
MARGIN = 1.06  # the house fills the free part of the page, with this much room around it


def camera_pose(world, top_down: bool = True, page: tuple[int, int] = DEFAULT_PAGE) -> dict:
    """Where the camera goes to frame `world`'s house on a page of `page` (width, height)
    pixels: position, look_at, up, fov (radians), near, far."""
    W, D = world.width, world.depth
    cx, cy = W / 2, -D / 2
    width, height = max(int(page[0]), 64), max(int(page[1]), 64)
    free = width - PANEL_PX if width - PANEL_PX >= 0.5 * width else width  # narrow pages: the panel floats over
    if not top_down:
        size = max(W, D)
        # The control panel covers the right of the page: look a little right of the centre.
        return {"position": (cx, cy - 0.95 * size - 1, 1.25 * size + 3), "look_at": (cx + 0.2 * size, cy, 0.5),
                "up": (0.0, 0.0, 1.0), "fov": TILTED_FOV * np.pi / 180.0, "near": 0.01, "far": 1000.0}
    per_px = max(W * MARGIN / free, D * MARGIN / height)  # house units per pixel
    half = per_px * height / 2  # half the view's height, at the floor
    fov = TOP_DOWN_FOV * np.pi / 180.0
    dist = half / np.tan(fov / 2)
    look_x = cx + (width - free) / 2 * per_px  # the house's centre in the middle of the free part
    z = 1.0  # fit at the walls' mid-height
    # Straight down, north up (a hair south of vertical keeps the orbit defined).
    return {"position": (look_x, cy - 1e-3 * dist, z + dist), "look_at": (look_x, cy, z),
            "up": (0.0, 0.0, 1.0), "fov": fov, "near": max(0.05, 0.5 * dist), "far": 2.0 * dist + 50.0}


def page_size(client) -> tuple[int, int]:
    """The page's canvas size in pixels, or `DEFAULT_PAGE` before it has said."""
    with contextlib.suppress(Exception):
        w, h = int(client.camera.image_width), int(client.camera.image_height)
        if w > 0 and h > 0:
            return w, h
    return DEFAULT_PAGE


def place_camera(client, pose: dict) -> None:
    """Move one page's camera to `pose` (a page that has not reported its camera yet is skipped)."""
    with contextlib.suppress(Exception):
        with client.atomic():
            cam = client.camera
            cam.up_direction = pose["up"]
            cam.near = pose["near"]
            cam.far = pose["far"]
            cam.position = pose["position"]
            cam.look_at = pose["look_at"]
            cam.fov = pose["fov"]


class Camera:
    """The cameras of `app`'s pages, framing its current run's house (see `ViewerApp`)."""

    def __init__(self, app, top_down: bool = True, follow: bool = False) -> None:
        self.app = app
        self.top_down = top_down
        self.follow = follow
        self._followed: tuple[float, float] | None = None  # the agent's cell centre the cameras last moved to
        self._sized: set[int] = set()  # pages framed for their own size

    def pose(self, top_down: bool | None = None, page: tuple[int, int] = DEFAULT_PAGE) -> dict:
        """Where the camera goes to frame the house on a page of `page` pixels: position,
        look_at, up, fov (radians), near, far.

        Top-down as set unless `top_down` says (`camera_pose` for the current house).
        """
        return camera_pose(self.app.env.unwrapped.world, self.top_down if top_down is None else top_down, page)

    def frame(self) -> None:
        """Frame the house for pages that open from now on and for every open page (each for
        its own size)."""
        pose = self.pose()
        cam = self.app.server.initial_camera
        cam.look_at = pose["look_at"]
        cam.position = pose["position"]
        cam.up = pose["up"]
        cam.fov = pose["fov"]
        cam.near = pose["near"]
        cam.far = pose["far"]
        for client in list(self.app.server.get_clients().values()):
            place_camera(client, self.pose(page=page_size(client)))
        self._followed = None

    def watch(self, client) -> None:
        """A new page: once it has said its size, frame the house for it (once)."""
        def sized(camera) -> None:
            if client.client_id in self._sized or page_size(client) == DEFAULT_PAGE:
                return
            self._sized.add(client.client_id)
            if self.app.env is not None:
                place_camera(client, self.pose(page=page_size(client)))
        client.camera.on_update(sized)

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
            pose = self.pose(page=page_size(clients[0]) if clients else DEFAULT_PAGE)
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
