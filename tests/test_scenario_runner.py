"""The headless runner: measures, checks, output files, exit codes and reproducibility."""

from __future__ import annotations

import json
import textwrap

import pytest

from seapot.cli import main
from seapot.run.headless import run_scenario
from seapot.scenario import load_scenario

TAXI = """
title = "taxi with a box"
[world]
house = "taxi"
[task]
goal = "yellow"
start = [0, 0, "south"]
[target]
add = [0, 1]
[[events]]
episode = 1
step = 2
remove = [0, 1]
[agent]
method = "seapot"
[run]
runs = 2
episodes = 4
quick = { runs = 1, episodes = 2 }
"""


def _file(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_outputs_and_their_contents(tmp_path):
    path = _file(tmp_path, TAXI + "[expect]\njump_start_at_least = 10\nsuccess_rate_at_least = 0.5\n")
    out = tmp_path / "out"
    result = run_scenario(load_scenario(path), out_dir=out)
    assert result.ok
    assert list(result.records) == ["seapot", "rmax"]  # rmax joined for the jump start
    assert result.episodes == {"seapot": 4, "rmax": 1}
    data = json.loads((out / "results.json").read_text())
    assert data["format"] == "seapot.scenario-results" and data["ok"] is True
    assert data["scenario"]["name"] == "case" and data["runs"] == 2
    seapot = data["methods"]["seapot"]
    assert len(seapot["runs"]) == 2 and len(seapot["runs"][0]["rewards"]) == 4
    assert set(seapot["metrics"]) >= {"success_rate", "mean_reward", "jump_start", "changes_detected",
                                      "exploration_steps"}
    assert seapot["metrics"]["jump_start"] == pytest.approx(
        seapot["metrics"]["first_reward"] - data["methods"]["rmax"]["metrics"]["first_reward"])
    lines = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    assert {x["method"] for x in lines} == {"seapot", "rmax"} and {x["run"] for x in lines} == {0, 1}
    edits = [x for x in lines if x["kind"] == "scenario_event"]
    assert len(edits) == 2 and edits[0]["action"] == "remove" and edits[0]["episode"] == 1
    ends = [x for x in lines if x["kind"] == "episode_end" and x["method"] == "seapot"]
    assert len(ends) == 8
    summary = (out / "summary.txt").read_text()
    assert "method" in summary and "jump start" in summary and "rmax" in summary
    assert "ok      expect.jump_start_at_least >= 10 (seapot)" in summary


def test_same_seed_same_files_byte_for_byte(tmp_path):
    path = _file(tmp_path, TAXI)
    for out in ("a", "b"):
        run_scenario(load_scenario(path), out_dir=tmp_path / out)
    run_scenario(load_scenario(path, ["agent.seed=1"]), out_dir=tmp_path / "c")
    for name in ("events.jsonl", "results.json", "summary.txt"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert (tmp_path / "a" / "events.jsonl").read_bytes() != (tmp_path / "c" / "events.jsonl").read_bytes()


def test_compared_methods_and_their_own_checks(tmp_path):
    path = _file(tmp_path, TAXI.replace("quick = { runs = 1, episodes = 2 }\n", "compare = [\"source\"]\n")
                 + textwrap.dedent("""
        [run.quick]
        runs = 1
        episodes = 2
        compare_episodes = 1
        [expect.source]
        success_rate_at_most = 1.0
    """))
    result = run_scenario(load_scenario(path), quick=True)
    assert result.episodes == {"seapot": 2, "source": 1}
    assert [c.key for c in result.checks] == ["expect.source.success_rate_at_most"]


def test_failed_checks_name_the_measured_value_and_exit_1(tmp_path, capsys):
    path = _file(tmp_path, TAXI + textwrap.dedent("""
        [expect]
        success_rate_at_least = 0.0
        exploration_steps_at_most = -1
        [[expect.change_detected]]
        cell = [4, 4]
        within_steps = 1
    """))
    code = main(["run", str(path), "--quick", "--no-progress", "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 1
    assert "ok      expect.success_rate_at_least >= 0 (seapot): measured" in out
    assert "FAILED  expect.exploration_steps_at_most <= -1 (seapot): measured" in out
    assert "FAILED  expect.change_detected[0] at (4, 4) within 1 steps of the run's start, every run: " \
           "measured run 0: never" in out
    assert "2 of 3 check(s) failed" in err
    assert json.loads((tmp_path / "out" / "results.json").read_text())["quick"] is True


def test_run_exits_0_when_every_check_holds_and_honours_seed_and_set(tmp_path, capsys):
    path = _file(tmp_path, TAXI + "[expect]\nsuccess_rate_at_least = 0.0\n")
    out = tmp_path / "o"
    code = main(["run", str(path), "--quick", "--seed", "7", "--set", "run.quick.episodes=3", "--out", str(out),
                 "--no-progress"])
    assert code == 0, capsys.readouterr()
    data = json.loads((out / "results.json").read_text())
    assert data["scenario"]["seed"] == 7 and data["methods"]["seapot"]["episodes"] == 3


def test_change_checks_count_from_an_event(tmp_path):
    text = textwrap.dedent("""
        [world]
        house = "household"
        [task]
        goal = "study"
        start = [2, 7, "east"]
        [[events]]
        episode = 1
        step = 3
        add = [[6, 8], [7, 8], [8, 8]]
        [run]
        episodes = 4
        [[expect.change_detected]]
        cell = [7, 8]
        near = 3
        after_event = 0
        within_steps = 200
    """)
    result = run_scenario(load_scenario(_file(tmp_path, text)))
    (check,) = result.checks
    assert check.ok, check.line()
    record = result.records["seapot"][0]
    origin = record.applied_events[0]
    assert origin > 0 and all(c["t"] <= origin or c["t"] > origin for c in record.changes)


def test_seapot_run_and_experiment_jobs_are_one_way_of_running(tmp_path):
    """The same scenario run by `seapot run` and as experiment jobs (in worker processes that
    load it from its tables) gives the same episodes: one way of running, one seed scheme."""
    import tomllib

    from seapot.run.jobs import Job
    from seapot.run.pool import run_jobs
    from seapot.run.session import seeds as run_seeds

    result = run_scenario(load_scenario(_file(tmp_path, TAXI)))
    data = tomllib.loads(TAXI)
    jobs = [Job.of(data, m, run=r, episodes=4, path=str(tmp_path / "case.toml")) for m in ("seapot", "rmax")
            for r in range(2)]
    stats = run_jobs(jobs[:2], tmp_path / "exp", workers=2, progress=False)
    for job in jobs[:2]:
        got = stats.results[job.key]
        assert got["rewards"] == result.records["seapot"][job.run].rewards
        assert got["changes"] == [{**c, "cell": list(c["cell"])} for c in result.records["seapot"][job.run].changes]
    # Methods share the run's seeds (common random numbers); runs do not.
    seeds = [run_seeds(j.load(), j.run, j.stream) for j in jobs]
    assert seeds[0] == seeds[2] and seeds[0] != seeds[1]
