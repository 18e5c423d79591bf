"""The visitor's edits, kept (web/keep.py), the restarts (web/restarts.py), "Block the way ahead"
(web/ahead.py) and the status's words (web/readout.py, web/display.py), without a browser."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from seapot.scenario import load_scenario
from voxelhome.blocks import OBSTACLE
from voxelhome.errors import WorldEditError
from web.ahead import cell_to_block, walk, way_cells
from web.app import ViewerApp
from web.checks import edit_problem
from web.keep import UserEdit, safe_stem, when
from web.legend import legend_entries
from web.readout import explain_mode
from web.scenarios import resolve_scenario
from web.tomlout import dumps

ROOT = Path(__file__).resolve().parents[1]


def test_toml_writer_round_trips_what_a_scenario_holds():
    tables = {"name": "x", "title": 'quote " and \\ and \x7f and é', "n": 3, "eps": 0.25, "on": True,
              "world": {"house": "household"}, "task": {"start": [2, 7, "north"]},
              "run": {"runs": 1, "quick": {"runs": 1, "episodes": 2}},
              "events": [{"episode": 1, "step": 4, "add": [[4, 6, "obstacle"]]}, {"episode": 2, "remove": [[4, 6]]}],
              "odd key": 1}
    assert tomllib.loads(dumps(tables)) == tables


def test_when_counts_as_scripted_events_do():
    class D:
        episode, t, done = 3, 7, False
    assert when(D()) == (3, 7)
    D.done = True  # between episodes: step 0 of the next
    assert when(D()) == (4, 0)
    assert when(None) == (0, 0)
    assert safe_stem("../../etc/passwd") == "passwd" and safe_stem("My house.toml") == "my-house"
    assert "/" not in safe_stem("../../x y") and safe_stem("") == "scenario" and safe_stem("..") == "scenario"


def test_undo_and_clear_take_the_edits_back(app):
    world = app.env.unwrapped.world
    app.place_obstacle(6, 6)
    app.place_obstacle(5, 6)
    app.remove_block(6, 6)
    assert [e.kind for e in app.keeper.edits] == ["place", "place", "remove"]
    assert app.keeper.undo() == "undid: remove at (6, 6)"
    assert world.voxels[6, 6, 1] == OBSTACLE
    assert app.keeper.clear() == "cleared your 2 edits: the house is as the scenario builds it"
    assert not world.is_blocked(6, 6) and not world.is_blocked(5, 6) and world.revision == 6
    assert app.keeper.undo() == "nothing to undo"


def test_edits_carry_across_restarts_and_method_switches_but_not_to_another_house(app):
    app.place_obstacle(6, 6)
    app.step(3)
    app.place_obstacle(8, 2)
    app.restart(method="dyna-q")
    world = app.env.unwrapped.world
    assert app.method == "dyna-q" and world.is_blocked(6, 6) and world.is_blocked(8, 2)
    assert [(e.episode, e.step) for e in app.keeper.edits] == [(0, 0), (0, 0)]  # in force from the start
    app.restart(method="seapot")
    assert app.env.unwrapped.world.is_blocked(8, 2)
    app.restart(resolve_scenario("taxi"))
    assert app.keeper.edits == [] and "were for the other house" in app.readout.log[-1].text


def test_the_last_restart_asked_for_wins(app):
    started, shown = [], []
    real = app.restart

    def slow(*args, **kwargs):
        started.append(args[1])
        time.sleep(0.4)  # building a run takes a while
        shown.append(real(*args, **kwargs))
        return shown[-1]

    app.restart = slow
    sc = app.scenario
    first = threading.Thread(target=app.restarts.ask, args=(sc, "bpr", dict(app.params), False))
    first.start()
    time.sleep(0.1)
    assert app.restarts.busy and "restarting..." in app.status_markdown()
    app.restarts.ask(sc, "rmax", dict(app.params), False)  # both asked within 0.5 s; a third too
    app.restarts.ask(sc, "dyna-q", dict(app.params), False)
    first.join(120)
    assert started == ["bpr", "dyna-q"]  # rmax was replaced while it waited
    assert shown == [False, True]  # BPR, built once dyna-q was asked for, was never shown
    assert app.method == "dyna-q" and not app.restarts.busy
    assert "restarting" not in app.status_markdown()


def test_a_click_during_a_restart_is_kept_for_the_new_run(app):
    real = app.restart
    clicked = threading.Event()

    def slow(*args, **kwargs):
        clicked.wait(5)
        return real(*args, **kwargs)

    app.restart = slow
    t = threading.Thread(target=app.restarts.ask, args=(app.scenario, "rmax", dict(app.params), False))
    t.start()
    time.sleep(0.1)
    assert app.place_obstacle(6, 6) == "placed obstacle at (6, 6)"
    assert app.readout.log[-1].text.endswith("(restarting: kept for the new run)")
    clicked.set()
    t.join(10)
    assert app.method == "rmax" and app.env.unwrapped.world.is_blocked(6, 6)


def test_save_as_scenario_then_seapot_run_reproduces_the_edits(app, tmp_path):
    app.step(4)
    app.place_obstacle(6, 6)  # episode 0, step 4
    app.step(2)
    app.place_obstacle(8, 2)  # episode 0, step 6
    app.remove_block(6, 6)  # episode 0, step 6
    path, text = app.keeper.save_scenario()
    assert path.parent == tmp_path / "saves" and path.suffix == ".toml"
    saved = load_scenario(path)
    assert [(e.episode, e.step, e.action, e.cells) for e in saved.events] == [
        (0, 4, "add", ((6, 6),)), (0, 6, "add", ((8, 2),)), (0, 6, "remove", ((6, 6),))]
    out = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "seapot.cli", "run", str(path), "--out", str(out), "--no-progress"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert res.returncode == 0, res.stderr[-2000:]
    applied = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    applied = [(r["scheduled_episode"], r["scheduled_step"], r["action"], [tuple(c) for c in r["cells"]])
               for r in applied if r.get("kind") == "scenario_event"]
    assert applied == [(0, 4, "add", [(6, 6)]), (0, 6, "add", [(8, 2)]), (0, 6, "remove", [(6, 6)])]


def test_export_run_writes_the_events_and_rewards(app):
    app.place_obstacle(6, 6)
    app.speed = 200
    while not app.stats.episode_rewards:
        app.step(50)
    path, text = app.keeper.export_run()
    data = json.loads(path.read_text())
    assert data["episode_rewards"] == app.stats.episode_rewards
    assert any(e["kind"] == "episode_end" for e in data["events"])
    assert data["edits"][0]["x"] == 6 and data["method"] == "seapot"


def test_block_the_way_ahead_drops_a_block_on_the_next_doorway_of_the_agents_way(app):
    env = app.env.unwrapped
    way = [tuple(c) for c in way_cells(env)]
    assert way[0] == app.agent_pose()[:2] and way[-1] == tuple(env.goal_cell(env.state))
    cell, why = cell_to_block(env)
    assert cell in way[1:-1] and env.world.voxels[cell[0], cell[1], 0] == 4  # a doorway ("door", floor level)
    assert app.editor.block_the_way() == f"placed obstacle at ({cell[0]}, {cell[1]})"
    assert env.world.is_blocked(*cell)
    assert walk(env.world, way[0], way[-1])[1:-1] != way[1:-1]  # the way goes round now
    env.world.place(0, 0, "obstacle")  # walks ignore nothing blocked: no way through walls
    assert walk(env.world, (2, 7), (0, 0)) == []


def test_block_the_way_ahead_refuses_when_nothing_may_be_blocked(app):
    env = app.env.unwrapped
    env.world.agent_cell = None
    import web.ahead as ahead
    real = ahead.edit_problem
    ahead.edit_problem = lambda *a: "needed"
    try:
        with pytest.raises(WorldEditError, match="needed by the task"):
            app.editor.block_the_way()
    finally:
        ahead.edit_problem = real


@pytest.mark.parametrize("method,mode,words", [
    ("ppr", "learn", "source policy reused"), ("ppr", "source", "reusing the source policy"),
    ("rs", "learn", "shaping reward"), ("bpr", "source", "Bayesian policy reuse"),
    ("rmax", "learn", "no transfer"), ("dyna-q", "learn", "no transfer"), ("seapot", "explore", "sub-space"),
    ("model_transfer", "learn", "replanned"), ("source", "source", "never adapted"),
])
def test_mode_words_fit_every_method(method, mode, words):
    text = explain_mode(mode, method)
    assert words in text and (method in ("rmax", "dyna-q") or "no transfer" not in text)


def test_every_methods_modes_have_words():
    from web.methods import method_names
    for method in method_names():
        for mode in ("source", "learn", "local", "explore", "manual"):
            assert explain_mode(mode, method) != mode


def test_the_status_says_manual_change_detected_here_and_the_new_episodes_numbers(app):
    app.manual("left")
    assert "mode **manual" in app.status_markdown()
    app.step(1)
    assert "mode **manual" not in app.status_markdown()
    assert "change detected here" in explain_mode("source", "seapot", changed_here=True)
    app.record.stats.changed_here = True
    assert "change detected here" in app.status_markdown() and "nothing changed here" not in app.status_markdown()
    while not app.stats.episode_rewards:
        app.step(1)
    s = app.snapshot()
    assert s["episode"] == 1 and s["step"] == 0 and s["reward"] == 0.0  # the new episode's, not the old one's
    assert UserEdit("place", 1, 2).event()["add"] == [[1, 2, "obstacle"]]


def test_step_pressed_while_preparing_is_taken_once_ready():
    gate = threading.Event()

    class Turner:  # turns for ever
        name, mode = "turner", "source"

        def begin_episode(self, *a):
            pass

        def act(self, state):
            return 1

        def observe(self, *a):
            pass

    def factory(env, method, params):
        gate.wait(20)  # preparing the agent takes a while
        return Turner()

    with ViewerApp(resolve_scenario("household"), agent_factory=factory, shadows=False, playing=False) as a:
        a.start(port=0, wait=False)
        a.step(1)
        a.step(1)
        assert "will be taken once the agent is ready" in a.status_markdown()
        gate.set()
        a.wait_ready()
        deadline = time.time() + 10
        while a.snapshot()["total_steps"] < 2:
            assert time.time() < deadline, "the steps asked for while preparing were lost"
            time.sleep(0.05)
        assert not a.playing


def test_the_subspace_fades_once_composed_and_goes_when_its_change_is_undone(app):
    app.manual("left")  # household: facing west, the way ahead goes through the doorway (2, 4)
    app.editor.block_the_way()
    for _ in range(60):
        app.step(5)
        if app.stats.counts.get("policy_composed"):
            break
    drawn = app.scene.drawn
    assert drawn["/seapot/closure"]["faded"] and "/seapot/closure_outline" not in drawn
    assert "/seapot/frontier" not in drawn and "closure (n = 3)" in app.status_markdown()
    app.place_obstacle(8, 2)  # another edit: the change stays
    assert app.keeper.undo() == "undid: place at (8, 2)" and "/seapot/closure" in app.scene.drawn
    assert app.keeper.undo().startswith("undid: place at")  # the block the change faced
    assert not any(name.startswith("/seapot/") for name in app.scene.drawn)
    assert "no sub-space yet" in app.status_markdown()


def test_the_best_local_goals_are_marked_apart_from_the_other_frontier_states(app):
    from seapot.events import SubspaceExtracted

    app.manual("left")
    app.editor.block_the_way()
    for _ in range(40):
        app.step(1)
        if app.stats.counts.get("subspace_extracted"):
            break
    ev = next(e for e in app.events if isinstance(e, SubspaceExtracted))
    env = app.env.unwrapped
    pot = np.asarray(ev.potentials)
    best = [g for g, p in zip(ev.local_goals, pot) if p >= pot.max() - 1e-9]
    goals = {tuple(int(v) for v in c) for c in env.state_cells(best)}
    frontier = {tuple(int(v) for v in c) for c in env.state_cells(list(ev.frontier))}
    drawn = app.scene.drawn["/seapot/local_goals"]
    assert goals and {tuple(int(v) for v in c) for c in drawn["cells"]} == goals and goals < frontier
    assert "best local goal" in [name for name, _, _ in legend_entries()]


@pytest.mark.parametrize("name", ["07_obstacle_dropped_mid_episode.toml", "14_malmo_cliff_walking.toml"])
def test_a_saved_scenario_keeps_the_files_own_events_and_worlds(tmp_path, name):
    spec = str(ROOT / "scenarios" / name)
    with ViewerApp(resolve_scenario(spec), shadows=False, playing=False, save_dir=str(tmp_path)) as a:
        a.start(port=0)
        world = a.env.unwrapped.world
        cell = next((x, y) for y in range(world.depth) for x in range(world.width)
                    if not world.is_blocked(x, y) and edit_problem(a.env, x, y) is None
                    and (x, y) != a.agent_pose()[:2])
        a.place_obstacle(*cell)
        path, _ = a.keeper.save_scenario()
        original = load_scenario(spec)
    saved = load_scenario(path)  # from another folder: a Malmo mission's path still resolves
    assert [e.cells for e in saved.events] == [e.cells for e in original.events] + [(cell,)]
    assert saved.world_source == original.world_source and saved.task == original.task
    assert saved.run.runs == 1 and saved.run.episodes >= 2


def test_a_page_cannot_make_the_server_write_without_end(app, monkeypatch):
    import web.keep
    monkeypatch.setattr(web.keep, "MAX_FILES", 3)
    for _ in range(3):
        path, _ = app.keeper.export_run()
        assert path.parent == app.keeper.save_dir
    with pytest.raises(ValueError, match="written its 3 files"):
        app.keeper.save_scenario()
    assert len(list(app.keeper.save_dir.iterdir())) == 3
