"""The opening view: top-down, all but orthographic, so the centre of every floor cell can be
clicked (no wall leans over a doorway), centred in the part of the page the panel leaves free."""

from __future__ import annotations

import numpy as np
import pytest

from voxelhome.blocks import block_id
from voxelhome.world import FEET
from web.camera import PANEL_PX, camera_pose
from web.raycast import raycast
from web.scenarios import house_scenarios, resolve_scenario

PAGES = [(900, 600), (1280, 720), (1920, 1080)]


def floor_cells(world):
    return [(x, y) for x in range(world.width) for y in range(world.depth) if not world.is_blocked(x, y)]


def doorways(world):
    return [tuple(int(v) for v in c) for c in np.argwhere(world.voxels[:, :, 0] == block_id("door"))]


def screen_ray(pose, page, target):
    """The ray a click on `target`'s screen point casts (a pinhole camera at `pose`)."""
    eye, look = np.array(pose["position"]), np.array(pose["look_at"])
    return eye, np.asarray(target, np.float64) - eye


@pytest.mark.parametrize("name", sorted(house_scenarios()))
@pytest.mark.parametrize("page", PAGES)
def test_every_floor_cell_is_hit_at_its_centre_from_the_opening_view(name, page):
    world = resolve_scenario(name).file.target_world
    pose = camera_pose(world, page=page)  # the opening view (top_down is the default)
    missed = []
    for x, y in floor_cells(world):
        origin, direction = screen_ray(pose, page, (x + 0.5, -y - 0.5, 1.0))
        hit = raycast(world.voxels, origin, direction)
        if hit is None or hit.adjacent() != (x, y, FEET):
            missed.append((x, y, None if hit is None else (hit.x, hit.y, hit.z)))
    assert missed == [], f"{len(missed)} floor cells of {name} cannot be clicked at their centre: {missed[:5]}"
    if name in ("household", "minecraft"):
        assert doorways(world)  # the houses with doorways have some to click


@pytest.mark.parametrize("page", PAGES)
def test_the_opening_view_fills_the_free_part_of_the_page_and_is_centred_there(page):
    world = resolve_scenario("minecraft").file.target_world
    pose = camera_pose(world, page=page)
    width, height = page
    eye = np.array(pose["position"])
    fov = pose["fov"]
    f = height / 2 / np.tan(fov / 2)  # pixels per unit of depth ratio
    assert eye[2] - 1.0 > 5 * max(world.width, world.depth)  # far above: near orthographic

    def px(point):  # straight down, north up
        d = eye[2] - point[2]
        return width / 2 + (point[0] - eye[0]) * f / d, height / 2 - (point[1] - eye[1]) * f / d

    left, top = px((0.0, 0.0, 1.0))
    right, bottom = px((world.width, -world.depth, 1.0))
    free = width - PANEL_PX
    assert 0 <= left and right <= free + 1 and 0 <= top and bottom <= height + 1  # all of it in view
    assert max((right - left) / free, (bottom - top) / height) > 0.9  # and filling it
    assert abs((left + right) / 2 - free / 2) < 2  # centred in the free part


def test_the_tilted_view_is_still_offered_and_leans_over_doorways():
    world = resolve_scenario("household").file.target_world
    pose = camera_pose(world, top_down=False)
    assert pose["fov"] > 0.5 and pose["position"][1] < -world.depth  # from the south, wide
    hidden = 0
    for x, y in doorways(world):
        hit = raycast(world.voxels, np.array(pose["position"]), np.array((x + 0.5, -y - 0.5, 1.0)) - pose["position"])
        hidden += hit is None or hit.adjacent() != (x, y, FEET)
    assert hidden > 0  # why the opening view is top-down
