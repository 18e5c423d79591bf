"""Click edits: a click's ray turned into a world edit, and the checks that refuse bad ones.

Split out of `web.app` so that what a person may do to the house (and why an edit is refused)
is read in one place. The `Editor` owns no state of its own: it is given the app, whose current
run (env, driver, ghost, swapped on a restart) it edits under the run lock and then the world's
lock, in that order. The click's ray is walked through the voxel grid (`web.raycast`); edits
that would make the task impossible are refused with the reason (`web.checks`). An edit also
goes to the ghost (the compare run), so both agents meet the same house.
"""

from __future__ import annotations

import numpy as np

from voxelhome.blocks import AIR, BLOCKS, OBSTACLE
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET
from web.ahead import cell_to_block
from web.checks import edit_problem
from web.raycast import agent_hit, raycast
from web.safety import finite_number

RAY_LIMIT = 1e6  # a click's ray: coordinates beyond this are not the house's space


class Editor:
    """The edits a page asks for, on `app`'s current run (see `ViewerApp`)."""

    def __init__(self, app) -> None:
        self.app = app

    def place_obstacle(self, x: int, y: int, block: str | int = OBSTACLE) -> str:
        """Drop a block at feet level on floor cell (x, y); returns what happened.

        Raises:
            WorldEditError: outside the house, on the agent, the cell is taken, or the block
                would make the task impossible (on a task landmark, or cutting one off).
        """
        app = self.app
        with app.run_lock:
            if app.driver is None:
                raise WorldEditError("the agent is still being prepared; edit the house in a moment")
            world = app.env.unwrapped.world
            x, y = cell_of(world, x, y)
            with world.lock:
                if world.inside(x, y) and not world.is_blocked(x, y):
                    problem = edit_problem(app.env, x, y, block)
                    if problem is not None:
                        raise WorldEditError(problem)
                edit = world.place(x, y, block, FEET)
            app.keeper.placed(x, y, edit.block)
            if app.ghost is not None:
                app.ghost.queue_edit("place", x, y, block)
        text = f"placed {BLOCKS[edit.block].name} at ({x}, {y})"
        app.note(text + self._kept())
        return text

    def remove_block(self, x: int, y: int) -> str:
        """Clear everything above the floor at (x, y); returns what happened.

        Raises:
            WorldEditError: outside the house or nothing there.
        """
        app = self.app
        with app.run_lock:
            world = app.env.unwrapped.world
            x, y = cell_of(world, x, y)
            with world.lock:
                edits = world.remove(x, y)
            app.keeper.removed(x, y, edits)
            if app.ghost is not None:
                app.ghost.queue_edit("remove", x, y)
            app.change_undone(x, y)
        names = sorted({BLOCKS[e.block].name for e in edits})
        text = f"removed {', '.join(names)} at ({x}, {y})"
        app.note(text + self._kept())
        return text

    def _kept(self) -> str:
        """What a visitor editing during a restart is told: the edit is kept for the new run."""
        return " (restarting: kept for the new run)" if self.app.restarts.busy else ""

    def block_the_way(self) -> str:
        """Drop an obstacle on the agent's way ahead (its next doorway, else a cell of its
        shortest walk to its goal); returns what happened.

        Raises:
            WorldEditError: no cell of the way may be blocked, or the agent is not ready.
        """
        app = self.app
        with app.run_lock:
            if app.driver is None:
                raise WorldEditError("the agent is still being prepared; edit the house in a moment")
            with app.env.unwrapped.world.lock:
                cell, why = cell_to_block(app.env)
                if cell is None:
                    raise WorldEditError(why)
                return self.place_obstacle(*cell)

    def edit_from_ray(self, origin, direction, remove: bool = False) -> str:
        """Apply the edit a click along this ray asks for; returns what happened.

        Dropping puts an obstacle on the face that was hit (on the floor, or against a wall's
        side); removing clears the column that was hit. The floor itself is never removed.

        Raises:
            WorldEditError: the click cannot be turned into an edit (and why), also when the
                ray is not one (not three finite numbers each, or no direction).
        """
        app = self.app
        origin, direction = ray_of(origin), ray_of(direction)
        if origin is None or direction is None or not np.any(direction):
            raise WorldEditError("that click's ray is not a ray through the house; nothing was edited")
        with app.run_lock:
            if app.driver is None:
                raise WorldEditError("the agent is still being prepared; edit the house in a moment")
            world = app.env.unwrapped.world
            with world.lock:
                hit = raycast(world.voxels, origin, direction)
                ax, ay, _ = app.agent_pose()
                t_agent = agent_hit(origin, direction, (ax, ay))
                if t_agent is not None and (hit is None or t_agent < hit.distance):
                    raise WorldEditError(f"that is the agent, at ({ax}, {ay}); click a floor cell beside it")
                if hit is None:
                    raise WorldEditError("the click hit nothing in the house")
                if remove:
                    if hit.z == 0:
                        raise WorldEditError(f"({hit.x}, {hit.y}) has only floor; nothing to remove")
                    return self.remove_block(hit.x, hit.y)
                x, y, z = hit.adjacent()
                if z != FEET or not world.inside(x, y):
                    raise WorldEditError(f"({hit.x}, {hit.y}) is already blocked; click a floor cell")
                if world.voxels[x, y, z] != AIR:
                    raise WorldEditError(f"({x}, {y}) is already taken")
                return self.place_obstacle(x, y)

    def on_click(self, event, remove: bool) -> None:
        """A page's click: the edit it asks for (through `app.edit_from_ray`), or why not."""
        try:
            self.app.edit_from_ray(event.ray_origin, event.ray_direction, remove=remove)
        except (WorldEditError, ValueError, TypeError) as exc:
            try:
                event.client.add_notification("Cannot edit there", str(exc), auto_close_seconds=4.0, color="red")
            except Exception:
                pass
            self.app.note(f"edit refused: {exc}")


def cell_of(world, x, y) -> tuple[int, int]:
    """(x, y) as a floor cell of `world`: whole numbers inside the house.

    Raises:
        WorldEditError: not whole numbers (a float, a bool, a string), or outside the house.
    """
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in (x, y)):
        raise WorldEditError(f"({repr(x)[:40]}, {repr(y)[:40]}) is not a cell of the house (cells are whole numbers)")
    x, y = int(x), int(y)
    if not world.inside(x, y):
        raise WorldEditError(f"({x}, {y}) is outside the house (x 0..{world.width - 1}, y 0..{world.depth - 1})")
    return x, y


def ray_of(vector) -> np.ndarray | None:
    """A click's ray origin or direction as three floats, or None when it is not three
    finite numbers within `RAY_LIMIT`."""
    try:
        values = list(vector)
    except TypeError:
        return None
    if len(values) != 3:
        return None
    numbers = [finite_number(v) for v in values]
    if any(v is None or abs(v) > RAY_LIMIT for v in numbers):
        return None
    return np.array(numbers, np.float64)
