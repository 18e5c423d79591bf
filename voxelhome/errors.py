"""Errors a user of the world can cause: a bad edit, house description or mission file."""

from __future__ import annotations


class VoxelHomeError(Exception):
    """Base class of voxelhome's user-facing errors."""


class WorldEditError(VoxelHomeError, ValueError):
    """An edit the world refuses (outside the house, on the agent, on an occupied cell)."""


class HouseError(VoxelHomeError, ValueError):
    """A house description that cannot be built (unknown legend character, bad landmark)."""


class MalmoError(VoxelHomeError, ValueError):
    """A Malmo mission file that cannot be read into a world."""


class TaskError(VoxelHomeError, ValueError):
    """A task that does not fit its house (unknown landmark, blocked start, bad option).

    `field` names the task's field at fault ("goal", "places[1]", "destination", ...), or ""
    when it is the task as a whole; `value` is what it held, so a caller can word its own
    message (a scenario file names its key and suggests the closest landmark).
    """

    def __init__(self, message: str, field: str = "", value: object = None) -> None:
        super().__init__(message)
        self.field, self.value = field, value
