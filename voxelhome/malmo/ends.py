"""Mission ends and rewards: quit blocks, quit positions, death in lava, and what each one pays.

Why a module: these become the terminal cells of `Mission.task()` (goal = "mission"); what a
Malmo reward depends on that voxelhome's state cannot remember is named here, not guessed.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from voxelhome.malmo.build import _Palette
from voxelhome.malmo.decorators import _Maze
from voxelhome.malmo.minecraft import _DEADLY
from voxelhome.malmo.numbers import _number, _types
from voxelhome.malmo.parse import _children, _find, _local
from voxelhome.tasks import MissionEnd
from voxelhome.world import World


_MAX_REWARD = 1e15  # a reward's magnitude (xs:decimal has no bound; float sums must stay exact enough)


_READ_HANDLERS = {"AgentQuitFromTouchingBlockType", "RewardForTouchingBlockType", "AgentQuitFromReachingPosition",
                  "RewardForReachingPosition", "RewardForMissionEnd", "RewardForSendingCommand"}


def _mission_ends(path: Path, agent: ET.Element, maze: _Maze | None, world: World, codes: np.ndarray,
                  palette: _Palette, origin: tuple[int, int], feet: int, start: tuple[int, int, int],
                  notes: list[str]) -> tuple[tuple[MissionEnd, ...], float, str | None]:
    """The first agent's terminal cells with their rewards, its step reward and goal landmark.

    A cell ends the mission where the agent touches a quit block (the blocks under its feet,
    at its feet and at its head; with ContinuousMovementCommands also a solid one it walks
    into from the next cell), stands within a quit marker's tolerance, or touches lava (death).
    """
    handlers = _find(agent, "AgentHandlers")
    found = {_local(e.tag) for e in handlers.iter()} if handlers is not None else set()
    others = sorted(t for t in found if t.startswith(("RewardFor", "AgentQuitFrom")) and t not in _READ_HANDLERS)
    if others:
        notes.append(f"mission handlers not imported: {', '.join(others)}")
    where = f"{path}: <AgentHandlers>"
    continuous = "ContinuousMovementCommands" in found
    walk = ~world.blocked

    def touching(types: list[str]) -> np.ndarray:
        mask = np.zeros(walk.shape, bool)
        for t in types:
            code = palette.codes.get(t)
            if code is None or t == "air":
                continue
            at = codes == code
            mask |= at.any(axis=2) & walk
            if continuous:  # walking against a solid block touches it
                wall = (at[:, :, 1] | at[:, :, 2]) & world.blocked
                mask |= _grow(wall) & walk
        return mask

    w, d = walk.shape
    cx = origin[0] + np.arange(w)[:, None] + 0.5
    cz = origin[1] + np.arange(d)[None, :] + 0.5

    def within(point: tuple[float, float, float], tolerance: float) -> np.ndarray:
        mx, my, mz = point
        return ((cx - mx) ** 2 + (feet - my) ** 2 + (cz - mz) ** 2 <= tolerance**2) & walk

    def marker(el: ET.Element, i: int, tag: str, tolerance_default: float | None):
        mw = f"{where} <{tag}> Marker #{i}"
        return (tuple(_number(el, a, mw) for a in "xyz"), abs(_number(el, "tolerance", mw, tolerance_default)), mw)

    step = 0.0
    for el in _children(handlers, "RewardForSendingCommand"):
        step += _number(el, "reward", f"{where} <RewardForSendingCommand>", -1.0, _MAX_REWARD)
    death, on_end = 0.0, {}
    for el in _children(handlers, "RewardForMissionEnd"):
        ew = f"{where} <RewardForMissionEnd>"
        death += _number(el, "rewardForDeath", ew, 0.0, _MAX_REWARD)
        for r in _children(el, "Reward"):
            on_end[r.get("description") or ""] = _number(r, "reward", ew, None, _MAX_REWARD)
    touch_rewards = [(_types(b, f"{where} <RewardForTouchingBlockType> Block"),
                      _number(b, "reward", f"{where} <RewardForTouchingBlockType> Block", None, _MAX_REWARD),
                      b.get("behaviour") or "oncePerBlock")
                     for el in _children(handlers, "RewardForTouchingBlockType") for b in _children(el, "Block")]
    reach_rewards = []
    for el in _children(handlers, "RewardForReachingPosition"):
        for i, m in enumerate(_children(el, "Marker"), 1):
            point, tol, mw = marker(m, i, "RewardForReachingPosition", None)
            reach_rewards.append((point, tol, _number(m, "reward", mw, None, _MAX_REWARD)))

    terminal = np.zeros(walk.shape, bool)
    name = np.full(walk.shape, "", dtype=object)
    end_bonus = np.zeros(walk.shape)

    def mark(mask: np.ndarray, label: str, bonus: float) -> None:
        new = mask & ~terminal
        name[new], end_bonus[new] = label, bonus
        terminal[new] = True

    for el in _children(handlers, "AgentQuitFromTouchingBlockType"):
        for b in _children(el, "Block"):
            desc = b.get("description") or ""
            for t in _types(b, f"{where} <AgentQuitFromTouchingBlockType> Block"):
                mask = touching([t])
                if not mask.any():
                    notes.append(f"AgentQuitFromTouchingBlockType {t}: no walkable cell touches it")
                mark(mask, desc or t, on_end.get(desc, 0.0) if desc else 0.0)
    quits = [(marker(m, i, "AgentQuitFromReachingPosition", 0.5), m.get("description") or "")
             for el in _children(handlers, "AgentQuitFromReachingPosition")
             for i, m in enumerate(_children(el, "Marker"), 1)]
    if maze is not None and maze.quit is not None:
        quits.append(((maze.quit[0], maze.quit[1], "maze"), maze.quit[2]))
    for i, ((point, tol, _), desc) in enumerate(quits, 1):
        mask = within(point, tol)
        if not mask.any():
            notes.append(f"AgentQuitFromReachingPosition ({point[0]:g}, {point[1]:g}, {point[2]:g}): no walkable "
                         f"cell of the world lies within its tolerance {tol:g}")
        mark(mask, desc or f"position_{i}", on_end.get(desc, 0.0) if desc else 0.0)
    mark(touching(list(_DEADLY)), "death", death)

    reward = np.where(terminal, step + end_bonus, 0.0)
    for types, r, behaviour in touch_rewards:
        mask = touching(types)
        reward[mask & terminal] += r
        if (mask & ~terminal).any():
            notes.append(f"RewardForTouchingBlockType {' '.join(types)} ({r:+g}, {behaviour}) is not imported where "
                         f"it does not end the mission: voxelhome's state does not remember what was touched")
    for point, tol, r in reach_rewards:
        mask = within(point, tol)
        reward[mask & terminal] += r
        if (mask & ~terminal).any():
            notes.append(f"RewardForReachingPosition ({point[0]:g}, {point[1]:g}, {point[2]:g}) ({r:+g}) is not "
                         f"imported where it does not end the mission: voxelhome's state does not remember it")
    if terminal[start[0], start[1]]:
        notes.append(f"the agent starts on a cell that ends the mission ({name[start[0], start[1]]})")

    groups: dict[tuple[str, float], list[tuple[int, int]]] = {}
    xs, ys = np.nonzero(terminal)
    for x, y in sorted(zip(xs.tolist(), ys.tolist()), key=lambda c: (c[1], c[0])):
        groups.setdefault((name[x, y], float(reward[x, y])), []).append((x, y))
    best = max((r for _, r in groups if r > 0), default=None)
    ends = tuple(MissionEnd(n, tuple(cells), r, r == best) for (n, r), cells in groups.items())
    return ends, step, _goal_landmark(world, ends, start)


def _goal_landmark(world: World, ends: tuple[MissionEnd, ...], start: tuple[int, int, int]) -> str | None:
    """The landmark of the best end's cell nearest the start (an existing one where it lies)."""
    best = [(abs(x - start[0]) + abs(y - start[1]), (y, x), e.name) for e in ends if e.success for x, y in e.cells]
    if not best:
        return None
    _, (y, x), label = min(best)
    for existing, cell in world.landmarks.items():
        if cell == (x, y) and existing == label:
            return existing
    label = label if label not in world.landmarks else f"{label}_goal"
    world.landmarks[label] = (x, y)
    return label


def _grow(mask: np.ndarray) -> np.ndarray:
    """The 4-neighbours of `mask`'s cells."""
    out = np.zeros_like(mask)
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out
