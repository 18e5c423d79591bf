"""A scenario's source knowledge, made afresh: what the agent knows of the source task.

Exact (`SourceKnowledge.from_model`) unless the file's `[source] learn_episodes` asks for
R-MAX learning (`seapot.source.learn_source`), from the scenario's own source generator. Runs
take it through the one cache (`seapot.run.cache.source_knowledge`), so every run and method
of a scenario shares one.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:
    from seapot.scenario.spec import Scenario


def source_rng(scenario: Scenario) -> np.random.Generator:
    """The source knowledge's generator (its sensor readings; R-MAX learning's choices)."""
    return np.random.default_rng(scenario.seed)


def build_source_knowledge(scenario: Scenario, rng: np.random.Generator | None = None,
                           on_episode: Callable | None = None):
    """The source task's `SourceKnowledge` (without `rng`: from `source_rng(scenario)`)."""
    from seapot.envs.contract import make_adapter
    from seapot.source import SourceKnowledge, learn_source

    rng = rng if rng is not None else source_rng(scenario)
    env = scenario.make_source_env()
    meta = {"scenario": scenario.name, "file": str(scenario.path)}
    if scenario.source.learn_episodes:
        return learn_source(env, make_adapter(env), scenario.source.learn_episodes, rng,
                            metadata=meta, on_episode=on_episode)
    return SourceKnowledge.from_model(env, rng, metadata=meta)


def source_parts(scenario) -> list[Any]:
    """What makes a scenario's source knowledge (its cache key, but for the code version)."""
    return ["source", world_key(scenario, "source"), scenario.seed]


def world_key(scenario, which: str) -> list[Any]:
    """What makes a scenario's source or target env: its world's blocks, the task, the options."""
    world = scenario.source_world if which == "source" else scenario.target_world
    voxels = hashlib.sha1(np.ascontiguousarray(world.voxels).tobytes()).hexdigest()
    return [voxels, list(world.voxels.shape), repr(world.landmarks), scenario.task, scenario.start,
            scenario.env_options, scenario.source.learn_episodes if which == "source" else None]
