"""A sub-space's life cycle: extracted where a change was seen, explored, then solved.

A region is one sub-space MDP (`seapot.subspace.Subspace`) with the explorer working in it
and the signal that started it. Its phase is explicit:

- EXPLORING: the explorer chooses the actions while the agent is in the closure. Meeting a
  change again inside a solved region returns it here.
- SOLVED: exploration stopped. For an explorer that learns, that is when no pair untried in
  the closure could still beat the known detour (its `settled()`); for one that learns
  nothing (random, epsilon-greedy), and in the paper's variant, it is when a local goal is
  reached (Algorithm 1, line 11).
- MERGED: a sub-space extracted over it took its closure in; it is explored no more.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from seapot.explorers import Explorer
from seapot.subspace import Subspace


class Phase(Enum):
    EXPLORING = "exploring"
    SOLVED = "solved"
    MERGED = "merged"  # became part of a larger sub-space extracted over it


@dataclass
class Region:
    """One extracted sub-space, its explorer and where it stands."""

    sub: Subspace
    explorer: Explorer
    trigger: str  # what started it: "bocpd", "model", "active" or "again" (a change met again)
    phase: Phase = Phase.EXPLORING
    steps: int = 0  # exploration steps in all
    spell: int = 0  # exploration steps since it was last (re)opened
    policy: dict[int, int] = field(default_factory=dict)  # the local policy when last solved

    @property
    def id(self) -> int:
        return self.sub.id

    @property
    def exploring(self) -> bool:
        return self.phase is Phase.EXPLORING

    def reopen(self) -> None:
        """A change met again inside: explore again, with what was learned kept."""
        if self.phase is Phase.MERGED:
            return
        self.phase, self.spell = Phase.EXPLORING, 0
        self.explorer.refresh()

    def settled(self, first_goal: bool) -> bool:
        """Whether exploration may stop now that the agent left the closure: at the first
        local goal (the paper's rule, and for explorers that learn nothing), else by the
        explorer's own stopping rule."""
        return first_goal or self.explorer.settled()

    def retire(self) -> None:
        self.phase, self.policy = Phase.MERGED, {}

    def solve(self) -> dict[int, int]:
        self.phase = Phase.SOLVED
        self.policy = self.explorer.local_policy()
        return self.policy


class Regions(list):
    """The agent's regions in the order extracted, with the look-ups acting and observing ask
    for every step kept between changes.

    A long run holds dozens of regions (the household sofa: about 80), and scanning them all
    on every step was a fifth of the paper variant's time. A region's phase and local policy
    change only through `Region.solve`, `reopen` and `retire`, and a solved closure only
    grows while it is explored again, so the owner calls `changed(region)` after each of
    those; the index of solved closures is mended for that region, the rest rebuilt lazily.
    """

    def __init__(self) -> None:
        super().__init__()
        self._open: list[Region] | None = None
        self._composed: dict[int, int] | None = None
        self._solved: dict[int, list[Region]] = {}  # closure state -> solved regions holding it
        self._indexed: dict[int, list[int]] = {}  # id(region) -> the states it is indexed under
        self._order: dict[int, int] = {}  # id(region) -> its place in the list

    def changed(self, *regions: Region) -> None:
        """`regions` were added, or their phase or local policy changed."""
        self._open = self._composed = None
        for r in regions:
            for s in self._indexed.pop(id(r), ()):
                self._solved[s].remove(r)
            if r.phase is Phase.SOLVED:
                states = r.sub.closure.tolist()
                for s in states:
                    self._solved.setdefault(s, []).append(r)
                self._indexed[id(r)] = states

    def append(self, region: Region) -> None:
        self._order[id(region)] = len(self)
        super().append(region)
        self.changed(region)

    def latest_holding(self, state: int) -> Region | None:
        """The latest region extracted whose closure holds `state`, of those not merged away
        (solved ones from the index, then the few being explored)."""
        best, at = None, -1
        for r in self._solved.get(state, ()):
            if self._order[id(r)] > at:
                best, at = r, self._order[id(r)]
        for r in self.open:
            if self._order[id(r)] > at and state in r.sub:
                best, at = r, self._order[id(r)]
        return best

    @property
    def open(self) -> list[Region]:
        """The regions being explored (a handful at most)."""
        if self._open is None:
            self._open = [r for r in self if r.exploring]
        return self._open

    def solved_holding(self, state: int) -> list[Region]:
        """The solved regions whose closure holds `state`."""
        return self._solved.get(state, [])

    def composed(self) -> dict[int, int]:
        """State -> action of the local policies not being explored, the latest region's
        where several hold a state (the paper's composition, all at once)."""
        if self._composed is None:
            policy: dict[int, int] = {}
            for r in self:
                if not r.exploring:
                    policy.update(r.policy)
            self._composed = policy
        return self._composed
