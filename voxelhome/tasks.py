"""Tasks: what the agent must do in a house, and the task variables they add to the state.

Both tasks follow the paper's taxi-like factoring, state = cell x heading x p x d:
- `PickAndPlace`: p is where the item is (one of the task's places, or `held`: the inventory
  bit), d is where it must go. |p| = places + 1, |d| = places.
- `Navigate`: no item (|p| = 1); d is the goal landmark, one of `goals`.
Rewards are the paper's: -1 a step, +20 on completing the task, -10 for an invalid pick up
or put down.
"""

from __future__ import annotations

from dataclasses import dataclass

from voxelhome.blocks import BY_NAME
from voxelhome.errors import TaskError

STEP_REWARD = -1.0
SUCCESS_REWARD = 20.0
INVALID_REWARD = -10.0


MISSION_GOAL = "mission"  # Navigate(goal="mission"): a Malmo mission's own goal, ends and rewards


@dataclass(frozen=True)
class MissionEnd:
    """Cells where the episode ends, and the whole reward of the step that enters them.

    A Malmo mission's ends (voxelhome.malmo): touching a quit block, reaching a quit position,
    dying in lava, each with the mission's reward for it.
    """

    name: str  # the quit's description, else the block type; "death" for lava
    cells: tuple[tuple[int, int], ...]
    reward: float
    success: bool = False  # the mission's best end (its largest positive reward)

    def as_dict(self) -> dict:
        """JSON-ready, as a task dict carries it."""
        return {"name": self.name, "cells": [list(c) for c in self.cells], "reward": self.reward,
                "success": self.success}


@dataclass(frozen=True)
class Navigate:
    """Reach a goal landmark.

    Args:
        goals: candidate goal landmarks (None: every landmark of the house); one is drawn
            per episode unless `goal` fixes it.
        goal: the goal for every episode, or None to draw one; "mission" asks a Malmo
            mission (the env's `malmo=`) for its own goal, ends and rewards.
        ends: cells that end the episode with their own reward (a mission's); they take
            precedence over the goal's +20 and lava's hazard reward.
        step_reward: the reward of every step that does not end the episode otherwise.
    """

    goals: tuple[str, ...] | None = None
    goal: str | None = None
    ends: tuple[MissionEnd, ...] = ()
    step_reward: float = STEP_REWARD

    kind = "navigate"

    def resolve(self, landmarks: list[str]) -> tuple[list[str], list[str]]:
        """(places, goals) as landmark names; places are empty for navigation."""
        if self.goal == MISSION_GOAL and MISSION_GOAL not in landmarks:
            raise TaskError('navigate: goal "mission" is a Malmo mission\'s own goal; it needs the mission '
                            '(malmo=FILE, or world.malmo in a scenario)', "goal", self.goal)
        if self.goals is not None and not self.goals:
            raise TaskError("navigate: goals is empty; list at least one landmark", "goals", [])
        if self.goal is not None:
            _check_names([self.goal], landmarks, "goal", "goal")
        goals = list(self.goals) if self.goals else ([self.goal] if self.goal else list(landmarks))
        _check_names(goals, landmarks, "goal", "goals" if self.goals else "goal")
        if len(set(goals)) != len(goals):
            raise TaskError(f"navigate: goals lists a landmark twice: {goals}", "goals", goals)
        if self.goal is not None and self.goal not in goals:
            raise TaskError(f"navigate: goal {self.goal!r} is not among goals {goals}", "goal", self.goal)
        return [], goals


@dataclass(frozen=True)
class PickAndPlace:
    """Pick the item up where it lies and put it down at the destination.

    Args:
        item: the pickable block type carried (for drawing and the inventory vector).
        places: landmarks where the item may lie or be delivered (None: every landmark).
        source: the item's start for every episode (None: drawn per episode).
        destination: the delivery landmark for every episode (None: drawn, != source).
    """

    item: str = "cup"
    places: tuple[str, ...] | None = None
    source: str | None = None
    destination: str | None = None

    kind = "pick_and_place"

    def resolve(self, landmarks: list[str]) -> tuple[list[str], list[str]]:
        if self.item not in BY_NAME or not BY_NAME[self.item].pickable:
            pickable = sorted(b.name for b in BY_NAME.values() if b.pickable)
            raise TaskError(f"pick_and_place: item {self.item!r} is not pickable; pickable items: {pickable}",
                            "item", self.item)
        places = list(self.places) if self.places is not None else list(landmarks)
        _check_names(places, landmarks, "place", "places")
        if len(set(places)) != len(places):
            raise TaskError(f"pick_and_place: places lists a landmark twice: {places}", "places", places)
        if len(places) < 2:
            raise TaskError(f"pick_and_place needs at least two places, got {places}",
                            "places" if self.places is not None else "", places)
        for key, name in (("source", self.source), ("destination", self.destination)):
            if name is not None and name not in landmarks:
                _check_names([name], landmarks, "place", key)
            if name is not None and name not in places:
                raise TaskError(f"pick_and_place: {name!r} is not among the places {places}", key, name)
        if self.source is not None and self.source == self.destination:
            raise TaskError(f"pick_and_place: source and destination are both {self.source!r}",
                            "destination", self.source)
        return places, places


Task = Navigate | PickAndPlace


def task_shape(places: list[str], goals: list[str]) -> tuple[int, int]:
    """(|p|, |d|): the item's places plus "held" (1 without an item), and the goals."""
    return (len(places) + 1 if places else 1), len(goals)


def state_count(n_cells: int, places: list[str], goals: list[str]) -> int:
    """States of a task in a house of `n_cells` cells: cell x heading x p x d."""
    n_p, n_d = task_shape(places, goals)
    return n_cells * 4 * n_p * n_d


def task_state_count(spec: str | Task | dict, world) -> int:
    """States of task `spec` in `world` (what its env's `n_states` will be), without building it."""
    places, goals = make_task(spec).resolve(list(world.landmarks))
    return state_count(world.n_cells, places, goals)


def _check_names(names: list[str], landmarks: list[str], what: str, field: str) -> None:
    for i, n in enumerate(names):
        if n not in landmarks:
            where = field if field in ("goal", "source", "destination") else f"{field}[{i}]"
            raise TaskError(f"unknown {what} landmark {n!r}; the house has: {', '.join(landmarks) or 'no landmarks'}",
                            where, n)


def make_task(spec: str | Task | dict) -> Task:
    """A task from a name ("navigate", "pick_and_place"), a dict of its fields, or itself."""
    if isinstance(spec, (Navigate, PickAndPlace)):
        return spec
    if isinstance(spec, str):
        spec = {"kind": spec}
    spec = dict(spec)
    kind = spec.pop("kind", "pick_and_place")
    cls = {"navigate": Navigate, "pick_and_place": PickAndPlace}.get(kind)
    if cls is None:
        raise TaskError(f"unknown task {kind!r}; tasks: navigate, pick_and_place")
    for key in ("goals", "places"):
        if key in spec and spec[key] is not None:
            spec[key] = tuple(spec[key])
    if kind == "navigate" and spec.get("ends"):
        try:
            spec["ends"] = tuple(e if isinstance(e, MissionEnd) else MissionEnd(
                str(e["name"]), tuple((int(x), int(y)) for x, y in e["cells"]), float(e["reward"]),
                bool(e.get("success", False))) for e in spec["ends"])
        except (KeyError, TypeError, ValueError) as exc:
            raise TaskError(f"task 'navigate': ends must be MissionEnds or dicts of name, cells, reward "
                            f"and success ({exc!r})") from None
    try:
        return cls(**spec)
    except TypeError as exc:
        raise TaskError(f"task {kind!r}: {exc}") from None
