"""The event stream: typed records of what an agent decided, shared by the runner and the viewer.

Agents emit events on an `EventBus`; the headless runner writes them as JSON lines and the
viewer draws them. Nothing else reaches into an agent to find out what happened, so every
decision worth explaining has an event type here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar

import numpy as np


Where = Callable[[int], str]  # names a state for a person: "(2, 7) facing north"


@dataclass(frozen=True)
class Event:
    """Base of all events: where in the run it happened."""

    kind: ClassVar[str] = "event"
    episode: int
    step: int

    def describe(self, where: Where = str) -> str:
        """One line for a person: the viewer's log, the demo's narration. `where` names a state."""
        return self.kind.replace("_", " ")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict with the event's kind first."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):
            out[f.name] = _plain(getattr(self, f.name))
        return out


@dataclass(frozen=True)
class StepTaken(Event):
    """One environment step; `mode` says which policy chose the action."""

    kind: ClassVar[str] = "step"
    state: int
    action: int
    next_state: int
    reward: float
    mode: str = "source"  # "source", "local" (a solved sub-space policy), "explore", "learn"


@dataclass(frozen=True)
class ChangeDetected(Event):
    """A state's observations no longer match the source task."""

    kind: ClassVar[str] = "change_detected"
    state: int
    probability: float
    signal: str  # "bocpd" (sensor), "model" (unexpected transition), "active", "again" (met again)

    def describe(self, where: Where = str) -> str:
        return f"change detected at {where(self.state)} ({self.signal}, probability {self.probability:.2f})"


@dataclass(frozen=True)
class SubspaceExtracted(Event):
    """A sub-space MDP around `state`: its n-step closure, frontier and ordered local goals."""

    kind: ClassVar[str] = "subspace_extracted"
    subspace_id: int
    state: int
    n: int
    closure: tuple[int, ...]
    frontier: tuple[int, ...]
    local_goals: tuple[int, ...]
    potentials: tuple[float, ...]

    def describe(self, where: Where = str) -> str:
        best = ", ".join(f"{where(g)} ({p:+.1f})" for g, p in list(zip(self.local_goals, self.potentials))[:2])
        return (f"sub-space {self.subspace_id}: n = {self.n}, {len(self.closure)} closure states, "
                f"{len(self.frontier)} frontier states; best local goals: {best or 'none'}")


@dataclass(frozen=True)
class ExplorationStep(Event):
    """A step taken while exploring a sub-space (inside the closure, by construction)."""

    kind: ClassVar[str] = "exploration_step"
    subspace_id: int
    state: int
    action: int
    next_state: int


@dataclass(frozen=True)
class LocalPolicySolved(Event):
    """Exploration reached a local goal; the sub-space MDP's policy is ready."""

    kind: ClassVar[str] = "local_policy_solved"
    subspace_id: int
    goal: int
    exploration_steps: int  # since the sub-space was opened, or last reopened to learn more
    policy: tuple[tuple[int, int], ...] = ()  # (state, action) pairs inside the closure

    def describe(self, where: Where = str) -> str:
        return (f"local policy {self.subspace_id} solved after {self.exploration_steps} exploration steps "
                f"(left at {where(self.goal)})")


@dataclass(frozen=True)
class PolicyComposed(Event):
    """The target policy now uses a local policy on `states` and the source policy elsewhere."""

    kind: ClassVar[str] = "policy_composed"
    subspace_id: int
    states: tuple[int, ...]

    def describe(self, where: Where = str) -> str:
        return f"policy composed: {len(self.states)} states of sub-space {self.subspace_id} leave the source policy"


@dataclass(frozen=True)
class EpisodeEnded(Event):
    """An episode finished (goal reached or truncated)."""

    kind: ClassVar[str] = "episode_end"
    total_reward: float
    success: bool

    def describe(self, where: Where = str) -> str:
        return (f"episode {self.episode} ended: reward {self.total_reward:.0f}, "
                f"{'success' if self.success else 'truncated'}")


Listener = Callable[[Event], None]


@dataclass
class EventBus:
    """Fan-out of events to listeners, in subscription order."""

    _listeners: list[Listener] = field(default_factory=list)

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Add `listener`; returns a function that removes it again."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def emit(self, event: Event) -> None:
        for listener in tuple(self._listeners):
            listener(event)

    @property
    def active(self) -> bool:
        """True when someone listens; agents may skip building costly events otherwise."""
        return bool(self._listeners)


class EventRecorder:
    """A listener that keeps events in memory, optionally filtered by kind."""

    def __init__(self, kinds: tuple[str, ...] | None = None) -> None:
        self.kinds = kinds
        self.events: list[Event] = []

    def __call__(self, event: Event) -> None:
        if self.kinds is None or event.kind in self.kinds:
            self.events.append(event)

    def of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]


def _plain(value: Any) -> Any:
    """numpy scalars/arrays and tuples to JSON-ready Python values."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value
