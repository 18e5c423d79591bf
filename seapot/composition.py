"""Policy composition (paper section 3.2): the target policy pi^T from what the agent knows.

Two ways, selected by `SeapotConfig.composition`:
- "planning" (the default): pi^T is the greedy policy of the target model (the source model
  patched by every transition seen, `seapot.target_model`). Where nothing changed that is the
  source policy (ties keep the source's action); next to a change it is the detour the model
  now knows; nowhere does a local policy overwrite source actions far from the change.
- "paper": the local policy of a solved sub-space inside its closure, the source policy
  elsewhere ("invoke the learned policy in that state ... then continue to follow the source
  task policy"); where sub-spaces overlap, the latest solved one holds the state.

The contract (tests/test_plugin_contracts.py checks it): `make_composition(name, model,
source_policy)`; the agent calls `act(state, regions, rng)` whenever no sub-space is being
explored there, and it returns a Python int in [0, A) for every state. With nothing learned
and no region it is the source policy (the jump start). Inside a solved region's closure it
is what was learned there: the region's local policy, or an action the target model rates
best. `policy(regions)` is an int array (S,) of valid actions; `replaced(region)` lists
closure states only.
"""

from __future__ import annotations

import numpy as np

from seapot.exceptions import ConfigError
from seapot.region import Region, Regions
from seapot.target_model import TargetModel

COMPOSITIONS = ("planning", "paper")


class PlanningComposition:
    """pi^T(s) = the target model's greedy action, the source's on ties."""

    name = "planning"

    def __init__(self, model: TargetModel, source_policy: np.ndarray) -> None:
        self.model, self.source_policy = model, source_policy

    def act(self, state: int, regions: list[Region], rng: np.random.Generator) -> int:
        return self.model.greedy(state, int(self.source_policy[state]), rng)

    def policy(self, regions: list[Region]) -> np.ndarray:
        return self.model.greedy_policy(self.source_policy)

    def replaced(self, region: Region) -> list[int]:
        """Closure states where pi^T no longer takes the source's action."""
        closure = np.asarray(region.sub.closure, dtype=np.int64)
        pi = [self.model.greedy(int(s), int(self.source_policy[s])) for s in closure]
        return [int(s) for s, a in zip(closure, pi) if a != self.source_policy[s]]


class PaperComposition:
    """pi^T(s) = a solved sub-space's local policy inside its closure, pi^S elsewhere."""

    name = "paper"

    def __init__(self, model: TargetModel, source_policy: np.ndarray) -> None:
        self.source_policy = source_policy

    def act(self, state: int, regions: list[Region], rng: np.random.Generator) -> int:
        if isinstance(regions, Regions):  # the agent's own: composed once per change
            a = regions.composed().get(int(state))
            return int(self.source_policy[state]) if a is None else a
        for region in reversed(regions):
            a = region.policy.get(int(state)) if not region.exploring else None
            if a is not None:
                return a
        return int(self.source_policy[state])

    def policy(self, regions: list[Region]) -> np.ndarray:
        pi = self.source_policy.copy()
        for region in regions:
            for s, a in region.policy.items():
                pi[s] = a
        return pi

    def replaced(self, region: Region) -> list[int]:
        return sorted(region.policy)


def make_composition(name: str, model: TargetModel, source_policy: np.ndarray):
    if name == "planning":
        return PlanningComposition(model, source_policy)
    if name == "paper":
        return PaperComposition(model, source_policy)
    raise ConfigError(f"unknown composition {name!r}; compositions: {', '.join(COMPOSITIONS)}")
