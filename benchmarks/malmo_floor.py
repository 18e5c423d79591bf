"""How long the largest Malmo world takes to import and to build as an env (issue 13).

A mission with an N x N planks floor (a gold block in the far corner) is loaded with
`load_mission`, then `VoxelHomeEnv` is built on it and reset once. Target: at most 2 s at the
importer's limit (`voxelhome.malmo.MAX_SIDE`); docs/malmo.md has the figures.
Run: python benchmarks/malmo_floor.py [N ...]   (default: 512 and MAX_SIDE; a larger N raises the limit)
"""

from __future__ import annotations

import resource
import sys
import tempfile
import time
import warnings
from pathlib import Path

import voxelhome.malmo as malmo
from voxelhome import VoxelHomeEnv


def measure(n: int) -> str:
    malmo.MAX_SIDE = max(malmo.MAX_SIDE, n)
    xml = f"""<Mission xmlns="http://ProjectMalmo.microsoft.com"><ServerSection><ServerHandlers>
      <FlatWorldGenerator/><DrawingDecorator>
      <DrawCuboid x1="0" y1="3" z1="0" x2="{n - 1}" y2="3" z2="{n - 1}" type="planks"/>
      <DrawBlock x="{n - 1}" y="3" z="{n - 1}" type="gold_block"/></DrawingDecorator></ServerHandlers></ServerSection>
      <AgentSection><AgentStart><Placement x="0.5" y="4" z="0.5"/></AgentStart></AgentSection></Mission>"""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "floor.xml"
        path.write_text(xml)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", malmo.MalmoImportWarning)
            t0 = time.perf_counter()
            mission = malmo.load_mission(path)
            t1 = time.perf_counter()
    env = VoxelHomeEnv(house=mission.world, task={"kind": "navigate", "goal": "gold_block"}, start=mission.start)
    t2 = time.perf_counter()
    env.reset(seed=0)
    t3 = time.perf_counter()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    return (f"N={n}: load {t1 - t0:.2f} s, env init {t2 - t1:.2f} s, first reset {t3 - t2:.2f} s, "
            f"total {t3 - t0:.2f} s; peak RSS so far {rss:.2f} GB")


if __name__ == "__main__":
    for n in [int(a) for a in sys.argv[1:]] or [512, malmo.MAX_SIDE]:
        print(measure(n), flush=True)
