"""The `[expect]` checks: each one a bound on a measure, or a property of the runs, checked.

`method_metrics` measures one method's runs (METRICS, docs/scenarios.md); `evaluate` checks a
scenario's expectations against what its runs did and gives one `CheckResult` each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from seapot.run.record import FINAL_EPISODES, RunRecord
from seapot.scenario.spec import METRICS, Bound, ChangeCheck, Scenario

if TYPE_CHECKING:
    from seapot.run.headless import ScenarioResult


@dataclass
class CheckResult:
    key: str  # "expect.success_rate_at_least"
    ok: bool
    wanted: str
    measured: str

    def line(self) -> str:
        return f"{'ok    ' if self.ok else 'FAILED'}  {self.key} {self.wanted}: measured {self.measured}"


def method_metrics(records: list[RunRecord], baseline: list[RunRecord] | None) -> dict[str, float | None]:
    """The measures of METRICS for one method's runs (jump start against `baseline`'s)."""
    rewards = [x for r in records for x in r.rewards]
    first = float(np.mean([r.rewards[0] for r in records]))
    out: dict[str, float | None] = {
        "success_rate": float(np.mean([x for r in records for x in r.successes])),
        "mean_reward": float(np.mean(rewards)),
        "first_reward": first,
        "final_reward": float(np.mean([np.mean(r.rewards[-FINAL_EPISODES:]) for r in records])),
        "jump_start": None if not baseline else first - float(np.mean([r.rewards[0] for r in baseline])),
        "changes_detected": float(np.mean([len(r.changes) for r in records])),
        "exploration_steps": float(np.mean([r.exploration_steps for r in records]))
        if any(r.explores for r in records) else None,
        "mean_steps": float(np.mean([x for r in records for x in r.steps])),
    }
    assert set(out) == set(METRICS)
    return out


def evaluate(scenario: Scenario, result: ScenarioResult) -> list[CheckResult]:
    """Every [expect] check against the measured runs."""
    ex = scenario.expect
    checks = [_bound(b, result, scenario.method) for b in ex.bounds]
    for method, bounds in ex.per_method.items():
        checks += [_bound(b, result, method, f"expect.{method}.") for b in bounds]
    main = result.records[scenario.method]
    if ex.local_goals_in_frontier:
        bad, total = sum(r.goals_outside_frontier for r in main), sum(r.subspaces for r in main)
        checks.append(CheckResult("expect.local_goals_in_frontier", bad == 0, "= true",
                                  f"{total - bad} of {total} sub-spaces have every local goal in the frontier"))
    if ex.exploration_in_subspace:
        bad, total = sum(r.steps_outside_subspace for r in main), sum(r.exploration_steps for r in main)
        checks.append(CheckResult("expect.exploration_in_subspace", bad == 0, "= true",
                                  f"{bad} of {total} exploration steps left their sub-space"))
    checks += [_change(c, main) for c in ex.change_detected]
    return checks


def _bound(b: Bound, result: ScenarioResult, method: str, prefix: str = "expect.") -> CheckResult:
    key = prefix + b.key.split(".")[-1]
    wanted = f"{'>=' if b.op == 'at_least' else '<='} {b.value:g} ({method})"
    value = result.metrics(method)[b.metric]
    if value is None:
        why = "no rmax run to compare with" if b.metric == "jump_start" else f"{method} does not explore sub-spaces"
        return CheckResult(key, False, wanted, f"nothing ({why})")
    return CheckResult(key, b.holds(value), wanted, f"{value:.4g}")


def _change(c: ChangeCheck, records: list[RunRecord]) -> CheckResult:
    sig = f" by {c.signal}" if c.signal else ""
    near = f" (or within {c.near} cells)" if c.near else ""
    since = f"events[{c.after_event}]" if c.after_event is not None else "the run's start"
    wanted = f"at ({c.cell[0]}, {c.cell[1]}){near}{sig} within {c.within_steps} steps of {since}, every run"
    found, ok = [], True
    for r in records:
        origin = 0 if c.after_event is None else r.applied_events.get(c.after_event)
        if origin is None:
            found.append(f"run {r.run}: events[{c.after_event}] never applied")
            ok = False
            continue
        hits = [ch["t"] - origin for ch in r.changes
                if ch["t"] > origin and (c.signal is None or ch["signal"] == c.signal)
                and abs(ch["cell"][0] - c.cell[0]) + abs(ch["cell"][1] - c.cell[1]) <= c.near]
        if hits and hits[0] <= c.within_steps:
            found.append(f"run {r.run}: step {hits[0]}")
        else:
            ok = False
            found.append(f"run {r.run}: " + (f"only at step {hits[0]}" if hits else "never"))
    return CheckResult(f"{c.key}", ok, wanted, "; ".join(found))
