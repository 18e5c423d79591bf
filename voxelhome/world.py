"""The voxel world: a grid of block ids that can be edited at any time, and what the agent senses.

Coordinates: `x` runs east (plan columns), `y` runs south (plan rows, north at the top of an
ASCII plan), `z` runs up. Level 0 is the floor, level 1 the agent's feet, level 2 its head.
A cell `(x, y)` is blocked when anything at feet or head level blocks movement; outside the
house counts as wall. Every edit bumps `revision` and is reported to listeners, so the agent,
the viewer and the logs can follow the world without polling it.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from enum import IntEnum
from typing import Callable

import numpy as np

from voxelhome.blocks import AIR, BLOCKS, BLOCKS_MOVEMENT, FLOOR, HAZARDS, OBSTACLE, WALL, block_id
from voxelhome.errors import WorldEditError

FEET, HEAD = 1, 2
# Heading vectors (dx, dy), indexed by heading: north, east, south, west.
HEADING_DX = (0, 1, 0, -1)
HEADING_DY = (-1, 0, 1, 0)


class Heading(IntEnum):
    """Where the agent faces; y grows southwards, so north is -y."""

    NORTH = 0
    EAST = 1
    SOUTH = 2
    WEST = 3

    @property
    def label(self) -> str:
        """"north", "east", "south" or "west"."""
        return self.name.lower()

    @classmethod
    def parse(cls, name: str) -> Heading:
        """A heading by its name, any case.

        Raises:
            ValueError: not one of north, east, south, west.
        """
        try:
            return cls[name.upper()]
        except KeyError:
            raise ValueError(f"unknown heading {name!r}; headings: north, east, south, west") from None


@dataclass(frozen=True)
class WorldEdit:
    """One change to the world, as listeners see it."""

    revision: int
    kind: str  # "place" or "remove"
    x: int
    y: int
    z: int
    block: int  # the block placed, or the block removed
    previous: int  # what was there before


EditListener = Callable[[WorldEdit], None]


class World:
    """A house's voxel grid plus its landmarks, with checked, observable edits.

    Args:
        voxels: block ids, shape (width, depth, height), height >= 3.
        landmarks: landmark name -> (x, y) floor cell.
        name: for messages.
    """

    def __init__(
        self,
        voxels: np.ndarray,
        landmarks: dict[str, tuple[int, int]] | None = None,
        name: str = "world",
    ) -> None:
        voxels = np.asarray(voxels, dtype=np.uint8)
        if voxels.ndim != 3 or voxels.shape[2] < 3:
            raise WorldEditError(f"{name}: voxels must have shape (width, depth, height>=3), got {voxels.shape}")
        self.voxels = voxels.copy()
        self.name = name
        self.landmarks: dict[str, tuple[int, int]] = dict(landmarks or {})
        self.revision = 0
        self.layout_revision = 0  # bumps only when the blocked or the hazard mask changes
        self.lock = threading.RLock()
        self.agent_cell: tuple[int, int] | None = None
        self._listeners: list[EditListener] = []
        self.blocked = self._compute_blocked()
        self.hazard = self._compute_hazard()

    # -- shape -----------------------------------------------------------------------------
    @property
    def width(self) -> int:
        return self.voxels.shape[0]

    @property
    def depth(self) -> int:
        return self.voxels.shape[1]

    @property
    def height(self) -> int:
        return self.voxels.shape[2]

    @property
    def n_cells(self) -> int:
        return self.width * self.depth

    def xy(self, cell: int) -> tuple[int, int]:
        """The (x, y) of a cell index (cell = y * width + x, as the state index counts them)."""
        return int(cell) % self.width, int(cell) // self.width

    def cell(self, x: int, y: int) -> int:
        """The cell index of (x, y)."""
        return int(y) * self.width + int(x)

    def reachable(self, cell: tuple[int, int], also_blocked: tuple[tuple[int, int], ...] = ()) -> np.ndarray:
        """(width, depth) bool mask of the cells the agent can walk to from (x, y) `cell`
        (with the cells `also_blocked` blocked too: what an edit would leave reachable)."""
        free = ~self.blocked
        for x, y in also_blocked:
            free[x, y] = False
        reach = np.zeros_like(free)
        reach[cell] = free[cell]
        while True:
            grown = reach.copy()
            grown[1:, :] |= reach[:-1, :]
            grown[:-1, :] |= reach[1:, :]
            grown[:, 1:] |= reach[:, :-1]
            grown[:, :-1] |= reach[:, 1:]
            grown &= free
            if np.array_equal(grown, reach):
                return reach
            reach = grown

    def inside(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.depth

    def copy(self) -> World:
        """An independent world with the same blocks and landmarks (no listeners)."""
        return World(self.voxels, self.landmarks, self.name)

    # -- listeners -------------------------------------------------------------------------
    def add_listener(self, listener: EditListener) -> Callable[[], None]:
        """Call `listener(edit)` after every edit; returns a function that unsubscribes."""
        self._listeners.append(listener)

        def remove() -> None:
            if listener in self._listeners:
                self._listeners.remove(listener)

        return remove

    # -- edits -----------------------------------------------------------------------------
    def place(self, x: int, y: int, block: str | int = OBSTACLE, z: int = FEET) -> WorldEdit:
        """Put `block` into the empty voxel (x, y, z).

        Raises:
            WorldEditError: outside the house, on the agent's cell (for a blocking block), or on
                a voxel that is not empty. Nothing changes then.
        """
        bid = block_id(block)
        with self.lock:
            self._check_voxel(x, y, z)
            if BLOCKS_MOVEMENT[bid] and z in (FEET, HEAD) and self.agent_cell == (x, y):
                raise WorldEditError(f"{self.name}: cannot place {BLOCKS[bid].name} at ({x}, {y}): the agent stands there")
            current = int(self.voxels[x, y, z])
            if current != AIR:
                raise WorldEditError(
                    f"{self.name}: cannot place {BLOCKS[bid].name} at ({x}, {y}, {z}): "
                    f"the cell holds {BLOCKS[current].name}; remove it first"
                )
            return self._set(x, y, z, bid, "place")

    def remove(self, x: int, y: int, z: int | None = None) -> list[WorldEdit]:
        """Clear voxel (x, y, z), or with `z=None` everything above the floor at (x, y).

        Raises:
            WorldEditError: outside the house, or nothing there to remove.
        """
        with self.lock:
            levels = [z] if z is not None else list(range(FEET, self.height))
            for level in levels:
                self._check_voxel(x, y, level)
            edits = [self._set(x, y, lv, AIR, "remove") for lv in levels if self.voxels[x, y, lv] != AIR]
            if not edits:
                where = f"({x}, {y}, {z})" if z is not None else f"({x}, {y})"
                raise WorldEditError(f"{self.name}: nothing to remove at {where}")
            return edits

    def set_block(self, x: int, y: int, z: int, block: str | int) -> WorldEdit | None:
        """Overwrite one voxel without the occupancy checks (bounds still checked).

        For builders and tasks (moving an item); user edits go through `place` / `remove`.
        """
        bid = block_id(block)
        with self.lock:
            self._check_voxel(x, y, z)
            if int(self.voxels[x, y, z]) == bid:
                return None
            return self._set(x, y, z, bid, "place" if bid != AIR else "remove")

    def _check_voxel(self, x: int, y: int, z: int) -> None:
        if not (self.inside(x, y) and 0 <= z < self.height):
            raise WorldEditError(
                f"{self.name}: ({x}, {y}, {z}) is outside the house "
                f"(x 0..{self.width - 1}, y 0..{self.depth - 1}, z 0..{self.height - 1})"
            )

    def _set(self, x: int, y: int, z: int, bid: int, kind: str) -> WorldEdit:
        previous = int(self.voxels[x, y, z])
        self.voxels[x, y, z] = bid
        self.revision += 1
        was_blocked = bool(self.blocked[x, y])
        now_blocked = bool(BLOCKS_MOVEMENT[self.voxels[x, y, FEET]] or BLOCKS_MOVEMENT[self.voxels[x, y, HEAD]])
        now_hazard = bool(HAZARDS[self.voxels[x, y, 0]] or HAZARDS[self.voxels[x, y, FEET]])
        if was_blocked != now_blocked or now_hazard != bool(self.hazard[x, y]):
            self.blocked[x, y] = now_blocked
            self.hazard[x, y] = now_hazard
            self.layout_revision += 1
        edit = WorldEdit(self.revision, kind, x, y, z, bid if kind == "place" else previous, previous)
        for listener in tuple(self._listeners):
            listener(edit)
        return edit

    # -- queries ---------------------------------------------------------------------------
    def _compute_blocked(self) -> np.ndarray:
        v = self.voxels
        return BLOCKS_MOVEMENT[v[:, :, FEET]] | BLOCKS_MOVEMENT[v[:, :, HEAD]]

    def _compute_hazard(self) -> np.ndarray:
        v = self.voxels
        return HAZARDS[v[:, :, 0]] | HAZARDS[v[:, :, FEET]]

    def is_hazard(self, x: int, y: int) -> bool:
        """True where stepping ends the episode: lava underfoot or at feet level."""
        return self.inside(x, y) and bool(self.hazard[x, y])

    def is_blocked(self, x: int, y: int) -> bool:
        """True outside the house or where something blocks feet or head."""
        return not self.inside(x, y) or bool(self.blocked[x, y])

    def top_block(self, x: int, y: int) -> int:
        """The highest non-air block id at (x, y); WALL outside the house."""
        if not self.inside(x, y):
            return WALL
        column = self.voxels[x, y]
        nz = np.flatnonzero(column)
        return int(column[nz[-1]]) if nz.size else AIR

    def body_block(self, x: int, y: int) -> int:
        """What occupies the agent's space at (x, y): feet level, else head level; WALL outside."""
        if not self.inside(x, y):
            return WALL
        feet = int(self.voxels[x, y, FEET])
        return feet if feet != AIR else int(self.voxels[x, y, HEAD])

    def free_cells(self) -> np.ndarray:
        """(k, 2) array of unblocked (x, y) cells."""
        return np.argwhere(~self.blocked)

    def landmark(self, name: str) -> tuple[int, int]:
        try:
            return self.landmarks[name]
        except KeyError:
            raise WorldEditError(
                f"{self.name}: unknown landmark {name!r}; landmarks: {', '.join(self.landmarks) or 'none'}"
            ) from None


def empty_voxels(width: int, depth: int, height: int = 3) -> np.ndarray:
    """A floor of planks with air above: the canvas houses are drawn on."""
    v = np.zeros((width, depth, height), dtype=np.uint8)
    v[:, :, 0] = FLOOR
    return v
