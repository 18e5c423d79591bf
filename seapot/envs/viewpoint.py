"""voxelhome's viewpoint as SEAPoT's sensor: the egocentric grid of blocks, as a vector.

`ViewpointSensor(env)` wraps a voxelhome env so that the contract's sensor is the view_size x
view_size window of body-level blocks ahead of the agent (row i: i cells ahead; column j: j
- half to the right), flattened, in place of the scalar distance. The readings are block ids,
exact (no noise), computed from the world for every pose, so a step's reading (`info["sensor"]`)
and the source's readings agree by construction; the task's item is left out (it is not part
of the house). Change detection then runs one detector per pose and component
(`seapot.change.ChangeMonitor`). benchmarks/vector_sensor.py measures it against the distance.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from voxelhome.blocks import AIR, WALL
from voxelhome.world import FEET, HEAD, HEADING_DX, HEADING_DY


class ViewpointSensor(gym.Wrapper):
    """A voxelhome env whose sensor is its viewpoint (see the module docstring)."""

    sensor_noise = 0.0
    sensor_range = None

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.base = env.unwrapped
        self._revision, self._table = -1, np.zeros((0, 0))

    def _views(self) -> np.ndarray:
        """(W * D * 4, view_size**2) block ids of every pose (cell * 4 + heading), cached per world edit."""
        world = self.base.world
        if world.revision == self._revision:
            return self._table
        size, half = self.base.view_size, self.base.view_size // 2
        feet, head = world.voxels[:, :, FEET].astype(np.int64), world.voxels[:, :, HEAD].astype(np.int64)
        body = np.pad(np.where(feet != AIR, feet, head), size, constant_values=WALL)
        cell = np.arange(world.n_cells)
        x, y = cell % world.width, cell // world.width
        i, j = np.meshgrid(np.arange(size), np.arange(size) - half, indexing="ij")
        views = np.zeros((world.n_cells, 4, size * size), np.float64)
        for h in range(4):
            fx, fy, rx, ry = HEADING_DX[h], HEADING_DY[h], HEADING_DX[(h + 1) % 4], HEADING_DY[(h + 1) % 4]
            vx = x[:, None] + i.ravel() * fx + j.ravel() * rx
            vy = y[:, None] + i.ravel() * fy + j.ravel() * ry
            views[:, h] = body[vx + size, vy + size]
        self._revision, self._table = world.revision, views.reshape(world.n_cells * 4, -1)
        return self._table

    def sensor_readings(self, states: np.ndarray) -> np.ndarray:
        """(k, view_size**2) exact readings in `states` (current world)."""
        return self._views()[np.asarray(states, dtype=np.int64) // self.base.task_slices]

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return obs, self._info(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._info(info)

    def _info(self, info: dict) -> dict:
        info["sensor"] = self._views()[int(info["state"]) // self.base.task_slices]
        return info
