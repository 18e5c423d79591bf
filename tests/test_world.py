"""World edits: valid and invalid ones, revisions, listeners, and the built-in houses."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from voxelhome import HOUSES, House, WorldEditError, get_house
from voxelhome.blocks import AIR, BY_NAME, OBSTACLE
from voxelhome.errors import HouseError


@pytest.fixture
def world():
    return get_house("household").build()


def test_place_and_remove_are_counted_and_observed(world):
    seen = []
    unsubscribe = world.add_listener(seen.append)
    assert not world.is_blocked(5, 5)
    edit = world.place(5, 5, "obstacle")
    assert world.is_blocked(5, 5) and world.revision == 1 and world.layout_revision == 1
    assert (edit.kind, edit.x, edit.y, edit.z, edit.block, edit.previous) == ("place", 5, 5, 1, OBSTACLE, AIR)
    removed = world.remove(5, 5)
    assert [e.kind for e in removed] == ["remove"] and removed[0].block == OBSTACLE
    assert not world.is_blocked(5, 5) and world.revision == 2
    assert [e.revision for e in seen] == [1, 2]
    unsubscribe()
    world.place(6, 5, "table")
    assert len(seen) == 2


def test_removing_a_wall_opens_the_cell(world):
    assert world.is_blocked(4, 0)
    edits = world.remove(4, 0)
    assert len(edits) == 2  # feet and head level
    assert not world.is_blocked(4, 0)


def test_non_blocking_edit_keeps_layout_revision(world):
    world.place(5, 5, "cup")
    assert world.revision == 1 and world.layout_revision == 0 and not world.is_blocked(5, 5)


@pytest.mark.parametrize(
    "args, message",
    [
        ((10, 0), "outside the house"),
        ((-1, 3), "outside the house"),
        ((1, 2), "holds table"),  # the table at (1, 2)
        ((0, 4), "holds stone"),  # a wall
    ],
)
def test_invalid_place_raises_and_changes_nothing(world, args, message):
    before = world.voxels.copy()
    with pytest.raises(WorldEditError, match=message):
        world.place(*args)
    assert np.array_equal(world.voxels, before) and world.revision == 0


def test_cannot_place_on_the_agent(world):
    world.agent_cell = (3, 3)
    with pytest.raises(WorldEditError, match="the agent stands there"):
        world.place(3, 3)
    assert world.revision == 0 and not world.is_blocked(3, 3)


def test_remove_nothing_raises(world):
    with pytest.raises(WorldEditError, match="nothing to remove"):
        world.remove(5, 5)
    with pytest.raises(WorldEditError, match="outside"):
        world.remove(99, 5)


def test_unknown_block_name_lists_known_ones(world):
    with pytest.raises(HouseError, match="unknown block 'sofaa'.*sofa"):
        world.place(5, 5, "sofaa")


def _connected(world) -> bool:
    free = {tuple(c) for c in world.free_cells()}
    start = next(iter(free))
    seen, todo = {start}, deque([start])
    while todo:
        x, y = todo.popleft()
        for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if (nx, ny) in free and (nx, ny) not in seen:
                seen.add((nx, ny))
                todo.append((nx, ny))
    return seen == free


@pytest.mark.parametrize("name, size", [("taxi", (5, 5)), ("household", (10, 10)), ("minecraft", (36, 22))])
def test_builtin_houses(name, size):
    w = HOUSES[name].build()
    assert (w.width, w.depth) == size
    assert len(w.landmarks) == 4
    assert _connected(w), "every free cell should be reachable from every other"
    for x, y in w.landmarks.values():
        assert not w.is_blocked(x, y)


def test_house_from_plan_and_cuboids():
    h = House(
        name="tiny",
        plan=["a..#", "...b"],
        landmarks={"a": "start", "b": "goal"},
        cuboids=[],
    )
    w = h.build()
    assert w.landmarks == {"start": (0, 0), "goal": (3, 1)}
    assert w.is_blocked(3, 0) and not w.is_blocked(1, 1)
    assert w.voxels[3, 0, 1] == BY_NAME["stone"].id and w.voxels[3, 0, 2] == BY_NAME["stone"].id


@pytest.mark.parametrize(
    "plan, landmarks, message",
    [
        (["..", "..."], {}, "same length"),
        ([".?"], {}, "unknown plan character '\\?'"),
        (["1."], {"1": "a", "2": "b"}, "not marked"),
    ],
)
def test_bad_house_descriptions(plan, landmarks, message):
    with pytest.raises(HouseError, match=message):
        House(name="bad", plan=plan, landmarks=landmarks).build()


def test_headings_cells_and_poses_are_said_once():
    import gymnasium as gym

    import voxelhome  # noqa: F401
    from voxelhome.world import Heading

    assert [h.label for h in Heading] == ["north", "east", "south", "west"]
    assert Heading.parse("South") is Heading.SOUTH
    with pytest.raises(ValueError, match="unknown heading"):
        Heading.parse("up")
    env = gym.make("voxelhome/HouseholdNav-v0").unwrapped
    w = env.world
    assert w.xy(w.cell(3, 7)) == (3, 7)
    s = env.encode(w.cell(3, 7), int(Heading.WEST), 0, 0)
    assert env.pose(s) == (3, 7, Heading.WEST)
    reach = w.reachable((2, 7))
    assert reach[2, 7] and reach[9, 9] and not reach[4, 0]  # (4, 0) is a wall
    w.place(2, 4)  # the doorway from the living room: the kitchen is still reached round it
    assert w.reachable((2, 7))[0, 0]
