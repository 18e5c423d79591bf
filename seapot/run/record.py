"""The run record: what one run of one method did, filled in from its event stream.

`Collector` listens to a run's events (steps, episode ends, changes detected, sub-spaces
extracted and explored, scripted events applied) and fills a `RunRecord`; nothing reaches into
the agent to find out what happened, but for `final_policy`, the policy it ended with.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from seapot.events import Event

FINAL_EPISODES = 10  # "final" measures average this many last episodes of a run (all, if fewer)


@dataclass
class RunRecord:
    """What one run of one method did (the per-episode lists have one entry per episode)."""

    method: str
    run: int
    rewards: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    changes: list[dict[str, Any]] = field(default_factory=list)  # non-active ChangeDetected
    exploration_steps: int = 0
    explores: bool = False  # the method reports sub-space exploration at all
    subspaces: int = 0
    started: dict[str, int] = field(default_factory=dict)  # sub-spaces started, by the signal that started them
    goals_outside_frontier: int = 0
    steps_outside_subspace: int = 0
    applied_events: dict[int, int] = field(default_factory=dict)  # event index -> global step applied
    waited: int = 0  # steps scripted events were held back (the agent stood on the cell)
    skipped: list[str] = field(default_factory=list)
    final_policy_return: float | None = None  # the final policy's exact expected return
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["rewards"] = [round(x, 6) for x in self.rewards]
        d["changes"] = [{**c, "cell": list(c["cell"])} for c in self.changes]
        d["applied_events"] = {str(k): v for k, v in self.applied_events.items()}
        return d


class Collector:
    """Listens to one run's event stream and fills its `RunRecord`."""

    def __init__(self, record: RunRecord, env) -> None:
        self.record, self.env = record, env.unwrapped
        self.t = 0  # steps taken in the run
        self.subspaces: dict[int, set[int]] = {}  # closure | frontier, grown
        self.signal = ""  # of the last change detected: a sub-space extracted next is its

    def __call__(self, e: Event) -> None:
        r, kind = self.record, e.kind
        if kind == "step":
            self.t += 1
        elif kind == "episode_end":
            r.rewards.append(float(e.total_reward))
            r.steps.append(int(e.step))
            r.successes.append(bool(e.success))
        elif kind == "change_detected":
            self.signal = e.signal
            if e.signal not in ("active", "again", "short"):  # not a change of the world
                x, y = (int(v) for v in self.env.state_cells(np.array([e.state]))[0])
                r.changes.append({"t": self.t + 1, "episode": e.episode, "state": int(e.state), "cell": (x, y),
                                  "signal": e.signal})
        elif kind == "subspace_extracted":
            r.explores = True
            r.subspaces += 1
            r.started[self.signal or "unknown"] = r.started.get(self.signal or "unknown", 0) + 1
            self.subspaces[e.subspace_id] = set(e.closure) | set(e.frontier)
            if not set(e.local_goals) <= set(e.frontier):
                r.goals_outside_frontier += 1
        elif kind == "exploration_step":
            r.explores = True
            r.exploration_steps += 1
            inside = self.subspaces.setdefault(e.subspace_id, set())
            if e.state not in inside:
                r.steps_outside_subspace += 1
            inside.add(e.next_state)  # ground found while exploring joins the sub-space
        elif kind == "scenario_event":
            r.applied_events[e.index] = self.t
            r.waited += e.waited
            if e.skipped:
                r.skipped.append(f"events[{e.index}]: {e.skipped}")


def final_policy(agent: Any) -> np.ndarray | None:
    """The policy an agent has ended with, if it can say (greedy, composed or exploited)."""
    for attr in ("composed_policy", "greedy_policy"):
        if hasattr(agent, attr):
            return np.asarray(getattr(agent, attr)(), dtype=np.int64)
    learner = getattr(agent, "learner", None)
    if learner is not None and hasattr(learner, "exploit_solution"):
        return np.asarray(learner.exploit_solution().policy, dtype=np.int64)
    policy = getattr(agent, "policy", None)
    return None if policy is None else np.asarray(policy, dtype=np.int64)
