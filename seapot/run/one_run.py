"""One run: a job executed through its scenario's `RunSession`, exactly as the viewer steps it.

`execute(job)` returns a `RunRecord`: per-episode rewards, steps and successes, the changes
detected and the sub-spaces explored; `run_job` is the same for a worker process (plain
data). The source knowledge or BPR's library comes from the one cache (`seapot.run.cache`).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

from seapot.events import Event, EventBus
from seapot.registry import get_method
from seapot.run.cache import policy_library, score_policy, source_knowledge
from seapot.run.jobs import Job
from seapot.run.record import Collector, RunRecord, final_policy
from seapot.run.session import start_run


def execute(job: Job, cache_dir: str | None = None, *, scenario=None,
            listeners: Sequence[Callable[[Event], None]] = (), on_episode: Callable[[], None] | None = None
            ) -> RunRecord:
    """Run one job through its scenario's `RunSession`; returns what the run did.

    Args:
        job: the run.
        cache_dir: where shared artifacts (source knowledge, BPR's library) are cached.
        scenario: the job's scenario, already loaded (default: `job.load()`).
        listeners: more listeners on the run's event stream (e.g. an event log).
        on_episode: called after each episode (progress bars).
    """
    t0 = time.perf_counter()
    scenario = scenario if scenario is not None else job.load()
    source, method = None, get_method(job.method)
    if method.uses_library:
        source = policy_library(job, cache_dir)
    elif method.uses_source:
        source = source_knowledge(scenario, cache_dir)
    bus = EventBus()
    params = None if job.params is None else dict(job.params)
    session = start_run(scenario, job.method, params, run=job.run, bus=bus, source=source, stream=job.stream)
    record = RunRecord(job.method, job.run)
    bus.subscribe(Collector(record, session.env))
    for listener in listeners:
        bus.subscribe(listener)
    for _ in range(job.episodes):
        session.run_episode()
        if on_episode is not None:
            on_episode()
    record.explores = record.explores or hasattr(session.agent, "exploration_steps")
    if job.evaluate:
        policy = final_policy(session.agent)
        if policy is not None:
            record.final_policy_return = score_policy(job, policy, cache_dir)
    record.seconds = time.perf_counter() - t0
    return record


def run_job(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """`execute` for a worker process: the record as plain data, with the job's key."""
    return {"key": job.key, **execute(job, cache_dir).to_dict()}
