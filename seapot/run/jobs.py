"""Jobs: one seeded run of one method on a scenario, named by its key.

A `Job` is one run of one method on one scenario: the scenario (its tables, as the loader
reads them), the method and its parameters, the run index and the number of episodes. Its
`key` is a hash of all of that, so a finished job is recognised by its result file
(`runs/<key>.json`, `seapot.run.store`) and never run twice: an interrupted experiment resumes
where it stopped, and claims that need the same run (claims 1 and 2 share theirs) share it. A
job carries its scenario as text, not as a `Scenario`, so a worker process rebuilds the very
scenario the parent loaded (`scenario_from`, once per process).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from typing import Any

@dataclass(frozen=True)
class Job:
    """One seeded run: `episodes` episodes of `method` on a scenario's target.

    Attributes:
        scenario: the scenario's tables as canonical JSON (what `load_scenario_dict` reads).
        method: a method of the registry.
        params: its parameters (None: the scenario's own for its method, none for others).
        run: the run index (0..runs-1).
        episodes: episodes in the run.
        stream: names the run's random stream (default: the scenario's name); runs that share
            it share start states and slips, whatever the method.
        library: BPR's extra worlds: (name, scenario JSON) whose target worlds are solved.
        evaluate: also score the agent's final policy exactly in the target.
        path: where the scenario came from (messages, and its default name).
        base_dir: where its relative paths start (a Malmo mission's; default: the current folder).
    """

    scenario: str
    method: str
    params: tuple[tuple[str, Any], ...] | None = None
    run: int = 0
    episodes: int = 1
    stream: str | None = None
    library: tuple[tuple[str, str], ...] = ()
    evaluate: bool = False
    path: str = "<string>"
    base_dir: str = ""

    @classmethod
    def of(cls, scenario_data: dict[str, Any], method: str, params: dict[str, Any] | None = None,
           **kw: Any) -> Job:
        """A job from a scenario's tables (a dict) and a method's parameters (a dict)."""
        return cls(canonical(scenario_data), method,
                   None if params is None else tuple(sorted(params.items())), **kw)

    @property
    def key(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True, default=list)
        return hashlib.sha1(text.encode()).hexdigest()[:20]

    def load(self):
        """The job's `Scenario` (loaded once per process)."""
        return scenario_from(self.scenario, self.path, self.base_dir)

    def cost(self) -> float:
        """A rough relative cost, to start long jobs first (state count x the method's `job_cost`)."""
        from seapot.registry import get_method

        return float(self.load().n_states) * get_method(self.method).job_cost * self.episodes


def canonical(data: Any) -> str:
    """Scenario tables as one JSON text: equal tables, equal text (and equal job keys)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)


_scenarios: dict[tuple[str, str, str], Any] = {}


def scenario_from(text: str, path: str = "<string>", base_dir: str = ""):
    """The `Scenario` of canonical tables (loaded once per process)."""
    from seapot.scenario import load_scenario_dict

    key = (text, path, base_dir)
    if key not in _scenarios:
        _scenarios[key] = load_scenario_dict(json.loads(text), path, base_dir or None)
    return _scenarios[key]


def remember(job: Job, scenario) -> None:
    """Let `job.load()` in this process return `scenario` (already loaded, its source cached)."""
    _scenarios[(job.scenario, job.path, job.base_dir)] = scenario


def job_for(scenario, method: str | None = None, params: dict[str, Any] | None = None, run: int = 0,
            episodes: int = 1, **kw: Any) -> Job:
    """A `Job` for one run of `method` (default: the scenario's) on a loaded `scenario`; this
    process's `job.load()` returns that very scenario."""
    method = method or scenario.method
    job = Job(canonical(scenario.tables), method, None if params is None else tuple(sorted(params.items())),
              run, episodes, path=str(scenario.path), base_dir=str(scenario.base_dir or ""), **kw)
    remember(job, scenario)
    return job
