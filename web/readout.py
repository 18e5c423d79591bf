"""What the viewer says in words: the event log and the numbers behind selective exploration.

`RunReadout` listens to one run's events (an `EventBus` listener) and keeps:

- the log: the last `LOG_LENGTH` events a person would read (every kind but the per-step ones),
  each with its episode and step, in the event's own words (`Event.describe`);
- the numbers behind the paper's claim, from events only (the viewer never looks inside an
  agent): the latest closure's size as a share of all states, exploration steps this episode
  and in total, and the states where a local policy replaced the source policy.

It also explains the agent's `mode` (which policy chose the last action) in a phrase.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

from seapot.events import (
    EpisodeEnded,
    Event,
    ExplorationStep,
    PolicyComposed,
    StepTaken,
    SubspaceExtracted,
)
from web.safety import md_escape

LOG_LENGTH = 20

# What each `mode` of `seapot.driver.Agent` means, for the status line.
MODES = {
    "source": "following the source policy (nothing changed here)",
    "local": "a local policy, learned where the world changed, replaces the source policy",
    "explore": "exploring the sub-space around a detected change (R-MAX inside the closure)",
    "learn": "learning the task from nothing (no transfer)",
    "manual": "you chose the action (keyboard); the agent learns from it",
}


# Where a method's modes mean something else than SEAPoT's (method -> mode -> words).
METHOD_MODES = {
    "source": {"source": "following the source policy, never adapted"},
    "ppr": {"source": "reusing the source policy (policy reuse chose it for this step)",
            "learn": "its own Q-learning chose, with the source policy reused now and then (transfer)"},
    "rs": {"learn": "Q-learning with the source value as a shaping reward (transfer through the reward)"},
    "bpr": {"source": "a stored policy, chosen for this episode by Bayesian policy reuse (transfer)"},
    "model_transfer": {"source": "the source model, patched by what it saw: the source policy still holds here",
                       "learn": "the patched model, replanned: its policy differs from the source's here"},
    "no_subspace": {"local": "the target model, patched and replanned, differs from the source policy here"},
}


def explain_mode(mode: str, method: str | None = None, changed_here: bool = False) -> str:
    """`mode` and what it means for `method`, e.g. "explore: exploring the sub-space ...";
    `changed_here`: a change was detected at this very step (the run may be paused on it)."""
    if changed_here and mode != "manual":
        return f"{mode}: change detected here; the agent adapts from the next step"
    words = METHOD_MODES.get(method or "", {}).get(mode, MODES.get(mode))
    return f"{mode}: {words}" if words else str(mode)


@dataclass(frozen=True)
class LogLine:
    episode: int
    step: int
    kind: str
    text: str

    def markdown(self) -> str:
        # Events name states and methods, notes quote what a client sent or a file said: all
        # are text, never Markdown or HTML (web.safety).
        text = md_escape(self.text)
        if self.kind == "change_detected":
            text = f"**{text}**"
        return f"| {self.episode} | {self.step} | {text} |"


class RunReadout:
    """The log and the live numbers of one run.

    Args:
        n_states: the env's number of states (for the closure's share).
        where: names a state for a person (passed to `Event.describe`).
    """

    def __init__(self, n_states: int, where=str) -> None:
        self.n_states = max(1, int(n_states))
        self.where = where
        self.log: deque[LogLine] = deque(maxlen=LOG_LENGTH)
        self.closure_size = 0
        self.closure_n: int | None = None
        self.exploration_episode = 0
        self.exploration_total = 0
        self.replaced: set[int] = set()
        self.local_steps = 0
        self._lock = threading.Lock()

    def __call__(self, event: Event) -> None:
        with self._lock:
            if isinstance(event, ExplorationStep):
                self.exploration_episode += 1
                self.exploration_total += 1
                return
            if isinstance(event, StepTaken):
                self.local_steps += event.mode == "local"
                return
            if isinstance(event, SubspaceExtracted):
                self.closure_size, self.closure_n = len(event.closure), int(event.n)
            elif isinstance(event, PolicyComposed):
                self.replaced.update(int(s) for s in event.states)
            elif isinstance(event, EpisodeEnded):
                self.exploration_episode = 0
            self.log.append(LogLine(int(event.episode), int(event.step), event.kind, event.describe(self.where)))

    def note(self, episode: int, step: int, text: str, kind: str = "note") -> None:
        """A line of the viewer's own (an edit, a refusal) in the log."""
        with self._lock:
            self.log.append(LogLine(int(episode), int(step), kind, text))

    def forget_subspace(self) -> None:
        """Its change was undone: the status no longer shows the closure."""
        with self._lock:
            self.closure_size, self.closure_n = 0, None

    @property
    def closure_share(self) -> float:
        return self.closure_size / self.n_states

    def numbers(self) -> str:
        """The live numbers as one Markdown line."""
        with self._lock:
            if self.closure_n is None:
                closure = "no sub-space yet"
            else:
                closure = (f"closure (n = {self.closure_n}) **{self.closure_size}** of {self.n_states:,} states "
                           f"(**{100 * self.closure_share:.1f}%**)")
            return (f"{closure} · exploration steps **{self.exploration_episode}** this episode, "
                    f"**{self.exploration_total}** in all · local policy replaces the source in "
                    f"**{len(self.replaced)}** states")

    def log_markdown(self) -> str:
        """The log, newest first, as a Markdown table."""
        with self._lock:
            lines = list(self.log)[::-1]
        if not lines:
            return "*No events yet: the agent reports detected changes, sub-spaces and episodes here.*"
        return "| ep. | step | event |\n|---:|---:|:---|\n" + "\n".join(line.markdown() for line in lines)
