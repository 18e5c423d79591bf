"""The headless runner: run a scenario's methods, measure, check its [expect] and write results.

`run_scenario(scenario)` runs every method of the scenario (its own, the compared ones, and
"rmax" for one episode when a jump start is checked) for the configured runs and episodes,
each run a `seapot.run.jobs.Job` executed on a fresh target through a `RunSession` (so scripted
events apply exactly as in the viewer, and seeds are those of `seapot experiment`). Every event goes
to `events.jsonl`, tagged with its method and run (unless [run] events = false or `seapot run
--no-events`; it stops at [run] events_max_mb, default 50 MB, with a final "events_truncated"
record); the measures and the checks go to `results.json` and a table to `summary.txt`. With
the same seed the files are the same, byte for byte (no wall-clock times in them).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Callable

from seapot.events import Event
from seapot.files import atomic_write
from seapot.registry import get_method
from seapot.run.cache import source_knowledge
from seapot.run.expect import CheckResult, evaluate, method_metrics
from seapot.run.jobs import job_for
from seapot.run.one_run import execute
from seapot.run.record import RunRecord
from seapot.scenario.limits import terminal_safe
from seapot.scenario.spec import Scenario


class EventFile:
    """events.jsonl, capped: past `max_bytes` nothing more is written but one final record,
    `{"kind": "events_truncated", ...}`, saying how many events were left out from where.

    Attributes:
        written, dropped: events written and left out; truncated: whether the cap was reached.
    """

    def __init__(self, stream: IO[str], max_bytes: int, on_truncated: Callable[[str], None] | None = None) -> None:
        self.stream, self.max_bytes, self.on_truncated = stream, int(max_bytes), on_truncated
        self.size = self.written = self.dropped = 0
        self.truncated = False
        self._at: dict[str, Any] = {}

    def write(self, record: dict[str, Any]) -> None:
        if self.truncated:
            self.dropped += 1
            return
        line = json.dumps(record, separators=(",", ":")) + "\n"
        if self.size + len(line) > self.max_bytes:
            self.truncated, self.dropped = True, 1
            self._at = {k: record[k] for k in ("method", "run", "kind", "episode", "step") if k in record}
            if self.on_truncated is not None:
                self.on_truncated(f"events.jsonl reached its cap of {self.max_bytes / 1e6:g} MB ([run] events_max_mb); "
                                  "later events are not written (a final 'events_truncated' record counts them)")
            return
        self.stream.write(line)
        self.size += len(line)
        self.written += 1

    def close(self) -> None:
        if self.truncated:
            self.stream.write(json.dumps({"kind": "events_truncated", "max_bytes": self.max_bytes,
                                          "written": self.written, "dropped": self.dropped,
                                          "first_dropped": self._at}, separators=(",", ":")) + "\n")
        self.stream.close()


class _EventLog:
    """Writes each event as one JSON line, tagged with method and run."""

    def __init__(self, log: EventFile | None, method: str, run: int) -> None:
        self.log, self.prefix = log, {"method": method, "run": run}

    def __call__(self, e: Event) -> None:
        if self.log is not None:
            self.log.write({**self.prefix, **e.to_dict()})


@dataclass
class ScenarioResult:
    scenario: Scenario
    quick: bool
    records: dict[str, list[RunRecord]]
    episodes: dict[str, int]
    checks: list[CheckResult]
    events: dict[str, Any] | None = None  # events.jsonl: written, dropped, truncated, max_bytes (None: not written)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def metrics(self, method: str) -> dict[str, float | None]:
        return method_metrics(self.records[method], self.records.get("rmax"))

    def to_dict(self) -> dict[str, Any]:
        sc = self.scenario
        settings = sc.settings(self.quick)
        return {
            "format": "seapot.scenario-results", "version": 1,
            "scenario": sc.describe(), "quick": self.quick,
            "runs": settings.runs,
            "methods": {
                m: {"episodes": self.episodes[m], "metrics": _round(self.metrics(m)),
                    "runs": [_record_dict(r) for r in recs]}
                for m, recs in self.records.items()
            },
            "checks": [{"key": c.key, "ok": c.ok, "wanted": c.wanted, "measured": c.measured} for c in self.checks],
            "ok": self.ok,
            "warnings": list(sc.warnings),
            "events": self.events,
        }

    def table(self) -> str:
        """The summary table: one row per method."""
        head = ["method", "episodes", "success", "mean reward", "first ep.", "jump start", "changes", "explore steps"]
        runs = self.scenario.settings(self.quick).runs
        rows = [head]
        for m in self.records:
            x = self.metrics(m)
            rows.append([m, f"{runs} x {self.episodes[m]}", f"{x['success_rate']:.2f}", f"{x['mean_reward']:.1f}",
                         f"{x['first_reward']:.1f}", "-" if x["jump_start"] is None else f"{x['jump_start']:+.1f}",
                         f"{x['changes_detected']:.1f}",
                         "-" if x["exploration_steps"] is None else f"{x['exploration_steps']:.1f}"])
        widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
        return "\n".join("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
                         for r in rows)

    def summary(self) -> str:
        """The summary text (user strings with control characters escaped: it goes to a terminal)."""
        sc = self.scenario
        lines = [sc.name if sc.title == sc.name else f"{sc.name}: {terminal_safe(sc.title)}", self.table()]
        if self.checks:
            lines.append("checks:")
            lines += [f"  {c.line()}" for c in self.checks]
        delays = sum(r.waited for recs in self.records.values() for r in recs)
        if delays:
            lines.append(f"note: scripted events waited {delays} step(s) in all for the agent to leave their cells")
        for recs in self.records.values():
            for r in recs:
                lines += [f"warning: {r.method} run {r.run}: {s} (skipped)" for s in r.skipped]
        lines += [f"warning: {w}" for w in sc.warnings]
        if self.events and self.events["truncated"]:
            lines.append(f"note: events.jsonl reached its cap of {self.events['max_bytes'] / 1e6:g} MB "
                         f"([run] events_max_mb); {self.events['dropped']:,} later event(s) were not written")
        return terminal_safe("\n".join(lines), keep_newlines=True)

    def write(self, out_dir: str | os.PathLike) -> None:
        out = Path(out_dir)
        atomic_write(out / "results.json", json.dumps(self.to_dict(), indent=2) + "\n")
        atomic_write(out / "summary.txt", self.summary() + "\n")


def run_scenario(scenario: Scenario, *, quick: bool = False, out_dir: str | os.PathLike | None = None,
                 progress: bool = False, events: bool | None = None,
                 on_truncated: Callable[[str], None] | None = None) -> ScenarioResult:
    """Run every method of `scenario` and check its expectations.

    Args:
        scenario: a loaded scenario.
        quick: use the [run.quick] settings (and its R-MAX source episodes).
        out_dir: where events.jsonl, results.json and summary.txt go (None: nowhere).
        progress: show a progress bar (stderr).
        events: write events.jsonl (None: as [run] events says, default true); it stops at
            [run] events_max_mb (default 50 MB) with a final "events_truncated" record.
        on_truncated: called once, with one line, when events.jsonl reaches its cap.
    """
    from tqdm import tqdm

    scenario = scenario.for_run(quick)
    settings = scenario.settings(quick)
    methods = scenario.methods(quick)
    if any(_uses_source(m) for m, _ in methods):
        _source_knowledge(scenario, progress)  # once, shared by every run and method
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
    write_events = settings.events if events is None else events
    log = None
    if out_dir is not None and write_events:
        log = EventFile(open(Path(out_dir) / "events.jsonl", "w"), int(settings.events_max_mb * 1e6), on_truncated)
    elif out_dir is not None:
        (Path(out_dir) / "events.jsonl").unlink(missing_ok=True)  # no stale log of an earlier run
    total = settings.runs * sum(eps for _, eps in methods)
    bar = tqdm(total=total, unit="ep", disable=not progress, desc=scenario.name, leave=False)
    records: dict[str, list[RunRecord]] = {m: [] for m, _ in methods}
    try:
        for run in range(settings.runs):
            for method, episodes in methods:
                records[method].append(_one_run(scenario, method, run, episodes, log, bar))
    finally:
        bar.close()
        if log is not None:
            log.close()
    info = None
    if log is not None:
        info = {"written": log.written, "dropped": log.dropped, "truncated": log.truncated,
                "max_bytes": log.max_bytes}
    result = ScenarioResult(scenario, quick, records, dict(methods), [], info)
    result.checks = evaluate(scenario, result)
    if out_dir is not None:
        result.write(out_dir)
    return result


def _source_knowledge(scenario: Scenario, progress: bool) -> None:
    """Make (and cache) the scenario's source knowledge; R-MAX learning shows its own bar."""
    from tqdm import tqdm

    episodes = scenario.source.learn_episodes
    if not episodes:
        source_knowledge(scenario)
        return
    with tqdm(total=episodes, unit="ep", disable=not progress, desc="learning the source", leave=False) as bar:
        source_knowledge(scenario, on_episode=lambda i, result, agent: bar.update(1))


def _uses_source(method: str) -> bool:
    return get_method(method).uses_source


def _one_run(scenario: Scenario, method: str, run: int, episodes: int, log, bar) -> RunRecord:
    def tick() -> None:
        bar.set_postfix_str(f"{method} run {run}", refresh=False)
        bar.update(1)

    job = job_for(scenario, method, None, run, episodes)
    return execute(job, scenario=scenario, listeners=[_EventLog(log, method, run)], on_episode=tick)


def _record_dict(r: RunRecord) -> dict[str, Any]:
    d = r.to_dict()
    return {k: d[k] for k in ("run", "rewards", "steps", "successes", "changes", "exploration_steps",
                              "subspaces", "applied_events", "waited", "skipped")}


def _round(d: dict[str, float | None]) -> dict[str, float | None]:
    return {k: (None if v is None else round(v, 6)) for k, v in d.items()}
