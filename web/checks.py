"""Edits that would break the task, found before they are made: the viewer refuses them.

A blocking block on a task landmark (where the item lies or is brought, the goal tile) makes
the task impossible, and so does one that cuts the agent off from any of those cells. The
world itself allows both (a scenario may want them); a person clicking in the viewer almost
never does, so the viewer says why it refuses instead of letting the agent fail silently.
"""

from __future__ import annotations


from voxelhome.blocks import BLOCKS_MOVEMENT, block_id


def task_cells(env) -> dict[tuple[int, int], str]:
    """The cells the task needs to stay free: (x, y) -> what is there, e.g. "kitchen (item)"."""
    env = env.unwrapped
    world = env.world
    out: dict[tuple[int, int], str] = {}
    item = env.item_cell() if hasattr(env, "item_cell") else None
    for name in list(getattr(env, "places", [])) + list(getattr(env, "goals", [])):
        cell = world.landmarks.get(name)
        if cell is not None:
            out.setdefault(tuple(int(c) for c in cell), name.replace("_", " "))
    if item is not None:
        out[tuple(item)] = f"{out.get(tuple(item), 'a cell')}, where the item lies"
    return out


def edit_problem(env, x: int, y: int, block: str | int = "obstacle") -> str | None:
    """Why placing `block` at (x, y) would break the task, or None when it would not.

    Only blocks that stop movement can break it. The agent's cell is where reachability is
    measured from (the env's current pose).
    """
    if not BLOCKS_MOVEMENT[block_id(block)]:
        return None
    needed = task_cells(env)
    if (x, y) in needed:
        return f"({x}, {y}) is the {needed[(x, y)]}: an obstacle there makes the task impossible"
    start = getattr(env.unwrapped, "start", None)
    if start is not None and (x, y) == (int(start[0]), int(start[1])):
        return f"({x}, {y}) is where the agent starts every episode: an obstacle there stops the next one"
    world = env.unwrapped.world
    free = ~world.blocked
    free[x, y] = False
    ax, ay, _ = env.unwrapped.pose(env.unwrapped.state)
    reach = world.reachable((ax, ay), also_blocked=((x, y),))
    cut = [name for cell, name in needed.items() if free[cell] and not reach[cell]]
    if cut:
        return f"an obstacle at ({x}, {y}) would cut the agent off from the {', '.join(cut)}"
    return None
