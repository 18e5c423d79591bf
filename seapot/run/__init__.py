"""Running: how a run of a scenario is made, one at a time or many at once.

`seapot.scenario` says what a file says; this package runs it, and nothing below it imports it
(tests/test_layers.py). Its rooms:

- `session`: one run step by step: its seeds, its agent, the scripted events (`RunSession`);
- `knowledge`: a scenario's source knowledge, made afresh;
- `jobs`: a seeded run of one method named by its key (`Job`);
- `cache`: the one artifact cache (source knowledge, BPR's library, the target's reference);
- `one_run`: a job executed through its session (`execute`), giving its `RunRecord`;
- `record`: what a run did, filled in from its event stream;
- `store`, `pool`: finished runs on disk, and many jobs in a process pool or on Dask;
- `expect`, `headless`: the `[expect]` checks, and `seapot run`'s runner that writes
  events.jsonl, results.json and summary.txt.

The viewer, the experiments and the command line use it.
"""

from seapot.run.cache import code_fingerprint, policy_library, score_policy, source_knowledge, target_reference
from seapot.run.jobs import Job, canonical, job_for, scenario_from
from seapot.run.one_run import execute, run_job
from seapot.run.record import FINAL_EPISODES, RunRecord
from seapot.run.session import (EventSchedule, RunSession, ScenarioEventApplied, ScenarioEventWarning, agent_for, seeds,
                                start_run)

__all__ = [
    "FINAL_EPISODES", "EventSchedule", "Job", "RunRecord", "RunSession", "ScenarioEventApplied", "ScenarioEventWarning",
    "agent_for", "canonical", "code_fingerprint", "execute", "job_for", "policy_library", "run_job", "scenario_from",
    "score_policy", "seeds", "source_knowledge", "start_run", "target_reference",
]
