"""The source policy, never adapted: what transfer without any adaptation does."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SourcePolicyConfig:
    """No parameters."""


class SourcePolicy:
    """Acts with the source policy in every state, learns nothing."""

    name = "source"
    mode = "source"

    def __init__(self, source) -> None:
        self.source = source  # kept whole: viewers draw its value function
        self.policy = np.asarray(source.source_policy, dtype=np.int64)

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        pass

    def act(self, state: int) -> int:
        return int(self.policy[state])

    def observe(self, *args) -> None:
        pass


def build(env, source, rng, config: SourcePolicyConfig, bus) -> SourcePolicy:
    return SourcePolicy(source)
