"""The scenario loader: what a valid file gives, and a clear message for every kind of bad input."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from seapot.cli import main
from seapot.run.cache import source_knowledge
from seapot.run.session import start_run
from seapot.scenario import ScenarioError, load_scenario, load_scenario_text
from seapot.source import SourceKnowledge

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

BASE = """
[world]
house = "household"

[task]
goal = "study"
start = [2, 7, "east"]
"""


def _load(text: str, tmp_path: Path, name: str = "s.toml", overrides=()):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return load_scenario(path, overrides)


def _error(text: str, tmp_path: Path, overrides=()) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        _load(text, tmp_path, overrides=overrides)
    return info.value


# -- what a valid file gives ------------------------------------------------------------------

def test_valid_file_gives_target_and_source_worlds(tmp_path):
    sc = _load(BASE + """
        [source]
        add = [[6, 8]]
        [target]
        remove = [1, 2]
        add = [[4, 6], [7, 8, "sofa"]]
        [agent]
        method = "seapot"
        n = 4
        seed = 3
    """, tmp_path, name="my_case.toml")
    assert sc.name == "my_case" and sc.title == "my_case"  # defaults: the file's stem
    assert (sc.method, sc.params, sc.seed) == ("seapot", {"n": 4}, 3)
    assert sc.start == (2, 7, 1)
    target = sc.make_env().unwrapped.world
    source = sc.make_source_env().unwrapped.world
    assert target.is_blocked(4, 6) and target.is_blocked(7, 8) and not target.is_blocked(1, 2)
    assert not target.is_blocked(6, 8)  # both differ from the base world, not from each other
    assert source.is_blocked(6, 8) and source.is_blocked(1, 2) and not source.is_blocked(4, 6)
    target.place(0, 0)  # each env gets its own copy of the world
    assert not sc.make_env().unwrapped.world.is_blocked(0, 0)


def test_source_knowledge_is_exact_by_default_and_cached(tmp_path):
    sc = _load(BASE + "[source]\nadd = [4, 6]\n", tmp_path)
    k = source_knowledge(sc)
    assert k is source_knowledge(sc)
    exact = SourceKnowledge.from_model(sc.make_source_env(), np.random.default_rng(0))
    np.testing.assert_array_equal(k.source_policy, exact.source_policy)
    np.testing.assert_allclose(k.value, exact.value)


def test_source_can_be_learned_with_rmax(tmp_path):
    sc = _load("""
        [world]
        house = "taxi"
        [task]
        goal = "blue"
        [source]
        learn_episodes = 3
    """, tmp_path)
    k = source_knowledge(sc)
    assert k.metadata["episodes"] == 3 and "exact model" not in str(k.metadata)


def test_inline_plan_with_legend_and_landmarks(tmp_path):
    sc = _load('''
        [world]
        plan = """
        A..#.
        ...Q.
        ....B
        """
        legend = { Q = "table" }
        landmarks = { A = "door", B = "desk" }
        [task]
        goal = "desk"
    ''', tmp_path)
    w = sc.make_env().unwrapped.world
    assert (w.width, w.depth) == (5, 3) and w.is_blocked(3, 1) and w.is_blocked(3, 0)
    assert w.landmarks == {"door": (0, 0), "desk": (4, 2)} and sc.start is None


def test_malmo_mission_relative_to_the_file():
    sc = load_scenario(SCENARIOS / "14_malmo_cliff_walking.toml")
    assert sc.world_source == "malmo" and sc.start == (6, 3, 2)
    assert not any("not modelled" in w for w in sc.warnings)  # its lava is modelled, a hazard
    assert sc.make_env().unwrapped.world.hazard.sum() == 210 - 38


def test_overrides_apply_before_validation(tmp_path):
    sc = _load(BASE + "[agent]\nn = 3\n[[events]]\nepisode = 1\nadd = [6, 8]\n", tmp_path,
               overrides=["agent.n=5", "run.episodes=7", "events[0].step=4", 'task.goal="bedroom"'])
    assert sc.params["n"] == 5 and sc.run.episodes == 7 and sc.events[0].step == 4
    assert sc.task["goal"] == "bedroom"


def test_pick_and_place_task(tmp_path):
    sc = _load("""
        [world]
        house = "household"
        [task]
        item = "book"
        from = "kitchen"
        to = "study"
    """, tmp_path)
    assert sc.task == {"kind": "pick_and_place", "item": "book", "source": "kitchen", "destination": "study"}
    env = sc.make_env()
    env.reset(seed=0)
    assert env.unwrapped.item_cell() == (0, 0)


# -- bad input: one message each, naming the file and the key --------------------------------

def test_toml_syntax_error_names_line_and_column(tmp_path):
    e = _error(BASE + "[agent]\nn 3\n", tmp_path)
    assert "s.toml, line 9, column 3: TOML syntax error: Expected '='" in str(e)
    assert str(e).endswith("(the line reads: n 3)")  # the offending line, quoted, on the same line
    assert "\n" not in str(e)


def test_unknown_table_names_the_closest_and_the_allowed(tmp_path):
    e = _error(BASE + "[agnet]\nn = 3\n", tmp_path)
    assert "s.toml: agnet: unknown table or key (did you mean 'agent'?)" in str(e)
    assert "allowed here: name, title, description, world, task" in str(e)


def test_unknown_key_names_the_closest_and_the_allowed(tmp_path):
    e = _error(BASE + "[agent]\nactive_epsilom = 0.1\n", tmp_path)
    assert e.key == "agent.active_epsilom"
    assert "unknown parameter of method 'seapot' (did you mean 'active_epsilon'?)" in str(e)
    assert "allowed here: method, seed, n, explorer, composition" in str(e)
    e = _error(BASE.replace("goal = ", "gaol = "), tmp_path)
    assert e.key == "task.gaol" and "unknown key of [task] (did you mean 'goal'?)" in str(e)


def test_unknown_task_key_lists_the_task_keys(tmp_path):
    e = _error(BASE + "max_step = 10\n", tmp_path)
    assert "task.max_step: unknown key of [task] (did you mean 'max_steps'?)" in str(e)
    e = _error(BASE + "kind = \"navigate\"\nitem = \"cup\"\n", tmp_path)
    assert "task.item: unknown key for a navigate task; allowed here: kind, goal, goals, start, max_steps" in str(e)


@pytest.mark.parametrize("snippet, key, message", [
    ("[run]\nepisodes = \"ten\"\n", "run.episodes", 'expected a whole number, got "ten" (a string)'),
    ("[run]\nepisodes = 3.0\n", "run.episodes", "write it without a decimal point"),
    ("[run]\nruns = 0\n", "run.runs", "must be between 1 and 1000, got 0"),
    ("[agent]\nactive_epsilon = 2.0\n", "agent.active_epsilon", "active_epsilon must be in [0, 1], got 2.0"),
    ("[agent]\nn = \"three\"\n", "agent.n", 'expected a value like 3, got "three" (a string)'),
    ("[agent]\nexplorer = \"teleport\"\n", "agent.explorer", "unknown explorer 'teleport'"),
    ("[agent]\npotential = \"manhatan\"\n", "agent.potential", "did you mean 'manhattan'?"),
    ("[agent]\nmethod = \"seapott\"\n", "agent.method", "unknown value 'seapott' (did you mean 'seapot'?)"),
    ("[world]\nslip = 1.5\n", None, None),  # a second [world] table is a TOML error
    ("[expect]\nsuccess_rate_at_least = 2\n", "expect.success_rate_at_least", "must be between 0.0 and 1.0"),
    ("[expect]\nsucess_rate_at_least = 0.9\n", "expect.sucess_rate_at_least", "did you mean 'success_rate_at_least'?"),
    ("[expect.rmax]\nsuccess_rate_at_most = 0.1\n", "expect.rmax", "add it to run.compare"),
    ("[run]\ncompare = [\"rmx\"]\n", "run.compare[0]", "unknown method 'rmx' (did you mean 'rmax'?)"),
])
def test_wrong_type_or_range(tmp_path, snippet, key, message):
    e = _error(BASE + snippet, tmp_path)
    if key is None:
        assert "TOML syntax error" in str(e)
        return
    assert e.key == key, str(e)
    assert message in str(e) and str(e).startswith(str(tmp_path / "s.toml"))


def test_events_are_checked_in_time_order_not_file_order(tmp_path):
    sc = _load(BASE + "[[events]]\nepisode = 2\nremove = [6, 8]\n[[events]]\nepisode = 1\nadd = [6, 8]\n", tmp_path)
    assert [e.action for e in sorted(sc.events, key=lambda e: e.when)] == ["add", "remove"]
    e = _error(BASE + "[[events]]\nepisode = 1\nremove = [6, 8]\n[[events]]\nepisode = 2\nadd = [6, 8]\n", tmp_path)
    assert e.key == "events[0].remove"


def test_task_start_heading(tmp_path):
    e = _error(BASE.replace('"east"', '"up"'), tmp_path)
    assert e.key == "task.start[2]" and "north, east, south, west or 0..3" in str(e)


@pytest.mark.parametrize("snippet, key, message", [
    ("[target]\nadd = [[12, 3]]\n", "target.add[0]", "cell (12, 3) is outside the house 'household' (x 0..9, y 0..9)"),
    ("[source]\nremove = [40, 1]\n", "source.remove", "cell (40, 1) is outside the house"),
    ("[[events]]\nepisode = 2\nadd = [3, -1]\n", "events[0].add", "cell (3, -1) is outside the house"),
    ("[[expect.change_detected]]\ncell = [10, 0]\nwithin_steps = 5\n", "expect.change_detected[0].cell",
     "outside the house"),
])
def test_cell_outside_the_house(tmp_path, snippet, key, message):
    e = _error(BASE + snippet, tmp_path)
    assert e.key == key and message in str(e)


def test_event_on_the_agent_is_rejected_when_known(tmp_path):
    e = _error(BASE + "[[events]]\nepisode = 3\nadd = [2, 7]\n", tmp_path)
    assert e.key == "events[0].add"
    assert "(2, 7) is the agent's start cell (task.start)" in str(e) and "on the agent" in str(e)
    e = _error(BASE + "[target]\nadd = [[2, 7]]\n", tmp_path)
    assert e.key == "target.add[0]" and "start cell" in str(e)
    # Later in an episode the agent may have moved on, but the next episode must find it free.
    e = _error(BASE + "[run]\nepisodes = 5\n[[events]]\nepisode = 1\nstep = 4\nadd = [2, 7]\n", tmp_path)
    assert "leaves the agent's start cell (2, 7) (task.start) blocked when episode 2 starts" in str(e)
    _load(BASE + "[[events]]\nepisode = 1\nstep = 4\nadd = [2, 7]\n"
                 "[[events]]\nepisode = 1\nstep = 9\nremove = [2, 7]\n", tmp_path)


def test_missing_malmo_file_lists_the_missions_there(tmp_path):
    e = _error(f'[world]\nmalmo = "{SCENARIOS}/malmo/nope.xml"\n[task]\ngoal = "start"\n', tmp_path)
    assert e.key == "world.malmo" and 'mission file "' in str(e) and "not found" in str(e)
    assert "cliff_walking_1.xml" in str(e)
    e = _error('[world]\nmalmo = "nope.xml"\n[task]\ngoal = "start"\n', tmp_path)
    assert f"looked for {tmp_path / 'nope.xml'}; paths are relative to the scenario file" in str(e)


@pytest.mark.parametrize("snippet, key, message", [
    ("[target]\nadd = [1, 2]\n", "target.add", "the cell holds table; remove it first"),
    ("[target]\nremove = [5, 5]\n", "target.remove", "nothing to remove at (5, 5)"),
    ("[target]\nadd = [9, 9]\n", "target.add", "the task's landmark 'study'"),
    ("[target]\nadd = [[4, 6], [7, 4]]\n", "task", "cannot be reached from the start (2, 7) in the target world"),
    ("[target]\nadd = [6, 8, \"sofaa\"]\n", "target.add", "unknown block \"sofaa\" (did you mean 'sofa'?)"),
    ("[target]\nadd = [6, 8]\nblock = \"air\"\n", "target.block", "unknown block 'air'"),
    ("[[events]]\nepisode = 1\nadd = [6, 8]\n[[events]]\nepisode = 2\nadd = [6, 8]\n",
     "events[1].add", "the cell holds obstacle; remove it first"),
    ("[[events]]\nepisode = 1\nremove = [6, 8]\n", "events[0].remove", "nothing to remove at (6, 8)"),
    ("[[events]]\nepisode = 1\n", "events[0]", "needs one of: add = [x, y]"),
    ("[[events]]\nepisode = 1\nadd = [6, 8]\nremove = [6, 8]\n", "events[0]", "has add and remove; give only one of"),
    ("[[events]]\nstep = 1\nadd = [6, 8]\n", "events[0].episode", "missing; this key is required"),
    ("[[events]]\nepisode = 1\nmove_item = \"bedroom\"\n", "events[0].move_item", "needs a pick_and_place task"),
    ("[[events]]\nepisode = 1\nadd = [6, 8]\n[[expect.change_detected]]\ncell = [6, 8]\nwithin_steps = 5\n"
     "after_event = 1\n", "expect.change_detected[0].after_event", "there is no events[1]"),
    ("[task]\n", None, None),
])
def test_edits_and_events_that_cannot_apply(tmp_path, snippet, key, message):
    if key is None:
        with pytest.raises(ScenarioError):  # events apply in time order / a second [task] table
            _load(BASE + snippet, tmp_path)
        return
    e = _error(BASE + snippet, tmp_path)
    assert e.key == key, str(e)
    assert message in str(e)


@pytest.mark.parametrize("text, key, message", [
    ('[world]\nhouse = "housefold"\n[task]\ngoal = "study"\n', "world.house", "did you mean 'household'?"),
    ('[task]\ngoal = "study"\n', "world", "missing; this key is required"),
    ('[world]\n[task]\ngoal = "study"\n', "world", "needs one of: house ="),
    ('[world]\nhouse = "taxi"\nplan = ["."]\n[task]\ngoal = "blue"\n', "world", "has house and plan; give only one"),
    ('[world]\nhouse = "taxi"\nlegend = {}\n[task]\ngoal = "blue"\n', "world.legend", "only goes with world.plan"),
    ('[world]\nhouse = "household"\n[task]\ngoal = "studdy"\n', "task.goal", "unknown landmark 'studdy' (did you mean 'study'?)"),
    ('[world]\nhouse = "household"\n[task]\n', "task", "say what to do"),
    ('[world]\nhouse = "household"\n[task]\nfrom = "kitchen"\nto = "kitchen"\n', "task.to", "same place as task.from"),
    ('[world]\nhouse = "household"\n[task]\nitem = "sofa"\n', "task.item", "unknown value 'sofa'"),
    # voxelhome's task rules (Task.resolve), said at the file's key:
    ('[world]\nhouse = "household"\n[task]\nplaces = ["kitchen", "studdy"]\n', "task.places[1]",
     "unknown landmark 'studdy' (did you mean 'study'?)"),
    ('[world]\nhouse = "household"\n[task]\nplaces = ["kitchen", "kitchen"]\n', "task.places", "twice"),
    ('[world]\nhouse = "household"\n[task]\nplaces = []\n', "task.places", "at least two places"),
    ('[world]\nhouse = "household"\n[task]\nplaces = ["kitchen", "study"]\nto = "bedroom"\n', "task.to",
     "'bedroom' is not among the places"),
    ('[world]\nhouse = "household"\n[task]\ngoals = ["study", "study"]\n', "task.goals", "twice"),
    ('[world]\nhouse = "household"\n[task]\ngoals = []\n', "task.goals", "goals is empty"),
    ('[world]\nhouse = "household"\n[task]\ngoals = ["study"]\ngoal = "kitchen"\n', "task.goal",
     "not among goals"),
    ('[world]\nplan = ["..A", "..", "B.."]\nlandmarks = {A = "a", B = "b"}\n[task]\ngoal = "a"\n', "world.plan",
     "rows must all have the same length: row 0 has 3 characters, row 1 has 2"),
    ('[world]\nplan = ["A.Z"]\nlandmarks = {A = "a"}\n[task]\ngoal = "a"\n', "world.plan", "unknown plan character 'Z'"),
    ('[world]\nplan = ["A.."]\nlegend = {QQ = "table"}\n[task]\ngoal = "a"\n', "world.legend.QQ", "single plan characters"),
    ('[world]\nplan = ["A.."]\nlegend = {Q = "tabel"}\n[task]\ngoal = "a"\n', "world.legend.Q", "did you mean 'table'?"),
    ('[world]\nhouse = "household"\n[task]\ngoal = "study"\nstart = [1, 2, 0]\n', "task.start", "blocked by table"),
    ('name = "a/b"\n[world]\nhouse = "household"\n[task]\ngoal = "study"\n', "name", "must be a plain name"),
])
def test_world_and_task_errors(tmp_path, text, key, message):
    e = _error(text, tmp_path)
    assert e.key == key, str(e)
    assert message in str(e)


def test_file_level_errors(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)
    (tmp_path / "latin1.toml").write_bytes(b'title = "caf\xe9"\n')
    with pytest.raises(ScenarioError, match="not UTF-8 text"):
        load_scenario(tmp_path / "latin1.toml")
    with pytest.raises(ScenarioError, match="at the end of the file"):
        load_scenario_text("a = [1,")


@pytest.mark.parametrize("assignment, message", [
    ("agent.n", "expected KEY=VALUE"),
    ("agent..n=3", "bad key"),
    ("task.goal.x=3", "task.goal is not a table"),
    ("events[3].step=1", "events does not exist"),
])
def test_bad_overrides(tmp_path, assignment, message):
    e = _error(BASE, tmp_path, overrides=[assignment])
    assert e.path == f"--set {assignment}" and message in str(e)


def test_override_values_are_checked_like_file_values(tmp_path):
    e = _error(BASE, tmp_path, overrides=["run.episodes=lots"])
    assert e.key == "run.episodes" and 'got "lots"' in str(e)


# -- the commands -----------------------------------------------------------------------------

def test_validate_prints_one_line_per_file_and_exits_nonzero(tmp_path, capsys):
    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(textwrap.dedent(BASE))
    bad.write_text(textwrap.dedent(BASE) + "[agnet]\n")
    assert main(["validate", str(good)]) == 0
    assert capsys.readouterr().out.startswith(f"ok: {good}")
    assert main(["validate", str(good), str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"error: {bad}: agnet: unknown table or key (did you mean 'agent'?)" in err
    assert "Traceback" not in err and "1 of 2 file(s) valid" in err


def test_run_reports_a_bad_file_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(textwrap.dedent(BASE) + "[target]\nadd = [[12, 3]]\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"seapot run: error: {bad}: target.add[0]: cell (12, 3) is outside the house 'household' "
                   "(x 0..9, y 0..9)"]


def test_the_change_detectors_settings_come_from_the_agent_table(tmp_path):
    spec = _load(BASE + "[agent]\ndetector = { threshold = 0.8, window = 20, run_cap = 24 }\n", tmp_path)
    session = start_run(spec, spec.method, dict(spec.params))
    settings = session.agent.monitor.detector.settings
    assert (settings.threshold, settings.window, settings.run_cap) == (0.8, 20, 24)
    e = _error(BASE + "[agent]\ndetector = { treshold = 0.8 }\n", tmp_path)
    assert e.key == "agent.detector" and "detector has no setting ['treshold']" in str(e), str(e)


def test_agent_settings_are_parsed_once_at_load_and_the_parsed_config_runs(tmp_path, monkeypatch):
    """[agent] is checked through the registry when the file loads; a run of the file's method
    uses that typed config instead of parsing the table again."""
    from seapot import registry

    calls = []
    real = registry.parse_params
    monkeypatch.setattr(registry, "parse_params", lambda *a: calls.append(a[0]) or real(*a))
    sc = _load(BASE + "[agent]\nmethod = \"seapot\"\nn = 2\n", tmp_path)
    assert calls == ["seapot"] and sc.config.n == 2
    session = start_run(sc)
    assert calls == ["seapot"] and session.agent.config is sc.config
    start_run(sc, "seapot", {"n": 3})  # other parameters are parsed, as before
    assert calls == ["seapot", "seapot"]


def test_a_scenario_is_frozen(tmp_path):
    """A worker rebuilds the scenario from its tables: a field changed in one process would
    silently differ there, so none can be changed in place."""
    import dataclasses

    sc = _load(BASE, tmp_path)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.seed = 13
    assert dataclasses.replace(sc, seed=13).seed == 13 and sc.seed == 0
