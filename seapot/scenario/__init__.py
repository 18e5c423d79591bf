"""Scenario files: a house, a task, how source and target differ, scripted edits, checks.

`load_scenario(path)` reads and validates a TOML scenario (format: docs/scenarios.md) into a
frozen `Scenario`, which says what the file says and makes the source and target
environments. Running one (seeds, source knowledge, agents, scripted events, jobs, `[expect]`
checks) is `seapot.run`'s; this package never imports it, so what a file says is one room and
how a run is made is another.
"""

from seapot.scenario.loader import load_scenario, load_scenario_dict, load_scenario_text
from seapot.scenario.schema import ScenarioError
from seapot.scenario.spec import METRICS, Bound, ChangeCheck, Expectations, RunSettings, Scenario, ScriptedEvent

__all__ = [
    "METRICS", "Bound", "ChangeCheck", "Expectations", "RunSettings", "Scenario", "ScenarioError", "ScriptedEvent",
    "load_scenario", "load_scenario_dict", "load_scenario_text",
]
