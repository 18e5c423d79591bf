"""Fuzzing the scenario loader: no input, however wrong, gets anything but a ScenarioError."""

from __future__ import annotations

import copy
import datetime
import json
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from seapot.scenario import ScenarioError, load_scenario_dict, load_scenario_text
from seapot.scenario.loader import BOUND_KEYS, TOP_KEYS, WORLD_KEYS

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
BASES = [tomllib.loads(p.read_text()) for p in sorted(SCENARIOS.glob("*.toml"))]
FUZZ = settings(max_examples=int(__import__("os").environ.get("SCENARIO_FUZZ_EXAMPLES", 250)), deadline=None, suppress_health_check=[HealthCheck.too_slow])

WORDS = ["household", "taxi", "minecraft", "study", "kitchen", "bedroom", "random", "mission", "north", "obstacle",
         "sofa", "table", "air", "cup", "seapot", "rmax", "source", "bocpd", "navigate", "pick_and_place",
         "malmo/cliff_walking_1.xml", "../", "", "x" * 300, "A..\n.B.", "é", "\x00"]
KEYS = sorted(set(TOP_KEYS) | set(WORLD_KEYS) | set(BOUND_KEYS) | {
    "goal", "goals", "item", "from", "to", "places", "start", "max_steps", "kind", "add", "remove", "block",
    "learn_episodes", "episode", "step", "move_item", "note", "method", "seed", "n", "active_epsilon", "explorer", "composition", "optimism",
    "potential", "signals", "actions", "runs", "episodes", "compare", "compare_episodes", "quick", "cell", "near",
    "within_steps", "after_event", "signal", "change_detected", "legend", "landmarks", "height", "A", "B", "X"})

scalars = st.one_of(
    st.integers(min_value=-2**63, max_value=2**63 - 1),
    st.sampled_from([0, 1, 2, 3, 5, 9, 10, 100, -1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.sampled_from(WORDS),
    st.text(max_size=8),
    st.dates(),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=5),
                            st.dictionaries(st.sampled_from(KEYS), inner, max_size=4)),
    max_leaves=12,
)


def _paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw):
    """A real scenario with a few values replaced, keys deleted or keys added."""
    data = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths))
        node = data
        for step in path[:-1]:
            node = node[step]
        what = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if what == "replace":
            node[path[-1]] = draw(values)
        elif what == "delete" and isinstance(node, dict):
            del node[path[-1]]
        elif isinstance(node, dict):
            node[draw(st.sampled_from(KEYS))] = draw(values)
    return data


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == float("inf") else "-inf" if v == float("-inf") else repr(v))
    if isinstance(v, (int, datetime.date)):
        return str(v) if not isinstance(v, datetime.date) else v.isoformat()
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


@FUZZ
@given(mutated())
def test_mutated_scenarios_fail_only_with_scenario_errors(data):
    try:
        load_scenario_dict(data, "fuzz.toml", SCENARIOS)
    except ScenarioError as exc:
        assert str(exc).startswith("fuzz.toml")


@FUZZ
@given(st.dictionaries(st.sampled_from(KEYS), values, max_size=6))
def test_arbitrary_tables_fail_only_with_scenario_errors(data):
    try:
        load_scenario_dict(data, "fuzz.toml", SCENARIOS)
    except ScenarioError:
        pass


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["world", "task", "target", "source", "agent", "run", "expect"]),
                          st.sampled_from(KEYS), values), max_size=8))
def test_toml_text_from_fragments(entries):
    tables: dict[str, list[str]] = {}
    for table, key, value in entries:
        tables.setdefault(table, []).append(f"{json.dumps(key)} = {_toml_value(value)}")
    text = "\n".join(f"[{t}]\n" + "\n".join(lines) for t, lines in tables.items())
    try:
        load_scenario_text(text, "fuzz.toml")
    except ScenarioError:
        pass


@FUZZ
@given(st.text(max_size=300))
def test_arbitrary_text(text):
    try:
        load_scenario_text(text, "fuzz.toml")
    except ScenarioError:
        pass


@FUZZ
@given(st.lists(st.text(alphabet="agentrunsk.[]0123=\"x ", max_size=20), max_size=3))
def test_arbitrary_overrides(assignments):
    text = (SCENARIOS / "07_obstacle_dropped_mid_episode.toml").read_text()
    try:
        load_scenario_text(text, "fuzz.toml", SCENARIOS, overrides=assignments)
    except ScenarioError:
        pass
