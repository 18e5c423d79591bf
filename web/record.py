"""What the agent has said so far: the counts and rewards the status shows, recent events, and
each state's sensor readings and change probabilities (the change plot, the paper's Figure 1).

Split out of `web.app` so the run's bookkeeping (fed by the event bus and by each step) is one
small object, started afresh on every restart, apart from how it is drawn (`web.display`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from seapot.events import ChangeDetected, EpisodeEnded, Event, ExplorationStep, StepTaken

HISTORY_CAP = 400  # readings kept per state for the change plot


@dataclass
class RunStats:
    """What the readout and the reward plot show."""

    episode: int = 0
    step: int = 0
    reward: float = 0.0
    total_steps: int = 0
    episode_rewards: list[float] = field(default_factory=list)
    last_event: str = "-"
    mode: str = ""  # who chose the last action ("manual" for a keyboard step); "" before any
    changed_here: bool = False  # a change was detected at the last step
    counts: dict[str, int] = field(default_factory=dict)


class RunRecord:
    """The current run's record; `state_text(state)` words a state for the event log.

    `pause_on_change` (the panel's checkbox) makes a detected change set `pause_now`, which the
    stepping loop acts on; `dirty` says the plots have something new to draw.
    """

    def __init__(self, state_text: Callable[[int], str]) -> None:
        self.state_text = state_text
        self.stats = RunStats()
        self.events: deque[Event] = deque(maxlen=2000)  # recent non-step events, for tests and the readout
        self.history: dict[int, deque] = {}  # state -> (visit, reading, P(change)) per visit
        self.watched_change: int | None = None  # the state of the last detected change
        self.pause_on_change = False
        self.pause_now = False
        self.dirty = True

    def reset(self) -> None:
        """Start afresh, for a new run (`pause_on_change`, a setting, is kept)."""
        self.stats = RunStats()
        self.events.clear()
        self.history.clear()
        self.watched_change = None
        self.pause_now = False

    def mark_dirty(self) -> None:
        self.dirty = True

    def on_event(self, event: Event) -> None:
        """The event bus's subscriber."""
        self.stats.counts[event.kind] = self.stats.counts.get(event.kind, 0) + 1
        if isinstance(event, (StepTaken, ExplorationStep)):  # one per step: counted, not narrated
            return
        self.events.append(event)
        self.stats.last_event = event.describe(self.state_text)
        if isinstance(event, EpisodeEnded):
            self.stats.episode_rewards.append(float(event.total_reward))
            self.stats.episode = event.episode + 1
        elif isinstance(event, ChangeDetected):
            self.stats.changed_here = True
            self.watched_change = int(event.state)
            series = self.history.get(int(event.state))
            if series:
                visit, reading, _ = series[-1]
                series[-1] = (visit, reading, max(float(event.probability), series[-1][2]))
            if self.pause_on_change:
                self.pause_now = True
        self.dirty = True

    def record_reading(self, agent, state: int, reading: float | None) -> None:
        """A visit to `state` with this sensor reading, and the agent's change probability there."""
        probe = getattr(agent, "change_probability", None)
        prob = float(probe(int(state))) if callable(probe) else 0.0
        series = self.history.setdefault(int(state), deque(maxlen=HISTORY_CAP))
        visit = series[-1][0] + 1 if series else 0
        series.append((visit, float("nan") if reading is None else float(reading), prob))
        self.dirty = True

    def watched_state(self, mode: str, current: int) -> int:
        """The state whose readings the change plot shows, for the menu's `mode`."""
        if mode.startswith("last change") and self.watched_change is not None:
            return self.watched_change
        return int(current)

    def reward_series(self, ghost=None) -> tuple[np.ndarray, ...]:
        """What the reward plot shows: episodes, then each agent's reward (NaN where not yet).

        The episode each agent is in counts too, with its reward so far, so the plot draws
        from episode 0 (R-MAX's first episode beside the agent can take minutes)."""
        runs = [(self.stats.episode_rewards, self.stats.reward)]
        if ghost is not None:
            runs.append((ghost.episode_rewards, float(ghost.driver.total_reward)))
        n = max(len(r) + 1 for r, _ in runs)
        out = [np.arange(n, dtype=np.float64)]
        for r, running in runs:
            col = np.full(n, np.nan)
            col[: len(r)] = r
            col[len(r)] = running
            out.append(col)
        return tuple(out)
