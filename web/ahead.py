"""The way ahead of the agent: its shortest walk to where the task sends it next, and the cell
on it where a dropped block makes the best demonstration ("block the way ahead").

The viewer does no RL here: this is a breadth-first walk over the house's free cells, from the
agent's cell to the env's current goal cell (the item while it lies, then where it goes).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from voxelhome.blocks import block_id
from web.checks import edit_problem


def walk(world, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]]:
    """The shortest 4-connected walk over free cells from `start` to `goal` (both included),
    or [] when there is none. Ties go to the first of north, east, south, west."""
    free = ~world.blocked
    free[start] = True
    came: dict[tuple[int, int], tuple[int, int] | None] = {start: None}
    todo = deque([start])
    while todo:
        cell = todo.popleft()
        if cell == goal:
            path = []
            while cell is not None:
                path.append(cell)
                cell = came[cell]
            return path[::-1]
        x, y = cell
        for nxt in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)):
            if world.inside(*nxt) and free[nxt] and nxt not in came:
                came[nxt] = cell
                todo.append(nxt)
    return []


def cell_to_block(env) -> tuple[tuple[int, int] | None, str]:
    """Where "block the way ahead" drops a block: the first doorway on the agent's way that may
    be blocked (`web.checks.edit_problem`), else the first such cell of the way; with why not
    when there is none."""
    env = env.unwrapped
    world = env.world
    state = env.state
    x, y, _ = env.pose(state)
    goal = tuple(int(c) for c in env.goal_cell(state))
    path = walk(world, (int(x), int(y)), goal)
    if len(path) < 3:
        return None, "the agent is at its goal or next to it: no way ahead to block"
    way = path[1:-1]  # never the agent's cell, never the goal
    door = block_id("door")
    doorways = [c for c in way if world.voxels[c[0], c[1], 0] == door]
    for cell in doorways + [c for c in way if c not in doorways]:
        if edit_problem(env, *cell) is None:
            return cell, ""
    return None, "every cell of the agent's way ahead is needed by the task (no way round it)"


def way_cells(env) -> np.ndarray:
    """The agent's way ahead as (k, 2) cells (for tests and a layer)."""
    env = env.unwrapped
    x, y, _ = env.pose(env.state)
    return np.array(walk(env.world, (int(x), int(y)), tuple(int(c) for c in env.goal_cell(env.state))), np.int64)
