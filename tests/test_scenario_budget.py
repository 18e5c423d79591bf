"""What `validate` passes, `run --quick` can run in bounded time and memory (issue 21).

Each case of the audit: a setting `validate` used to pass that `run --quick` could not run (a
MemoryError or IndexError traceback, a hang, every episode failing without a word), now refused
by the loader that `validate` and `run` share, in one line, exit 2. Also the event log's switch
and cap, and user strings escaped on the terminal.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from seapot.cli import main
from seapot.scenario import ScenarioError, load_scenario
from seapot.scenario import limits as L

ROOT = Path(__file__).resolve().parent.parent
FIG1 = (ROOT / "scenarios" / "01_figure1_obstacle_added.toml").read_text()


def _file(tmp_path: Path, text: str = FIG1, name: str = "s.toml", **replace: str) -> Path:
    for old, new in replace.items():
        repl = new if "\\1" in new else (lambda m, new=new: new)  # a group reference, or literal text
        text, n = re.subn(old, repl, text, count=1, flags=re.M)
        assert n == 1, old
    path = tmp_path / name
    path.write_text(text)
    return path


def _refused(capsys, path: Path, *fragments: str, command: str = "validate", extra=()) -> str:
    """`seapot validate` and `seapot run --quick` both refuse `path` in one line, exit 2."""
    for argv in (["validate", str(path), *extra], ["run", "--quick", "--no-progress", "--out",
                                                    str(path.parent / "out"), str(path), *extra]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and len(lines[0]) <= L.MESSAGE_MAX_CHARS, err
        for fragment in fragments:
            assert fragment in lines[0], lines[0]
    return lines[0]


DYNA = {r'^method = "seapot"': 'method = "dyna-q"'}


@pytest.mark.parametrize("steps, fragment", [
    (2_000_000_000, "2,000,000,000 simulated updates a real step; at most 10,000"),  # was: MemoryError traceback
    (50_000_000, "50,000,000 simulated updates a real step"),  # was: a hang
])
def test_dyna_q_planning_steps_are_bounded(tmp_path, capsys, steps, fragment):
    path = _file(tmp_path, **DYNA, **{r"^n = 3": f"planning_steps = {steps}"})
    _refused(capsys, path, "agent.planning_steps", fragment)


def test_dyna_q_planning_updates_over_the_quick_run_are_bounded(tmp_path, capsys):
    path = _file(tmp_path, **DYNA, **{r"^n = 3": "planning_steps = 10000",
                                      r"^quick = .*": "quick = { runs = 20, episodes = 20 }",
                                      r"^start = (.*)": "start = \\1\nmax_steps = 1000"})
    _refused(capsys, path, "agent.planning_steps", "updates a step x up to 400,000 quick steps")


def test_detector_run_cap_is_bounded_and_its_memory_stated(tmp_path, capsys):
    path = _file(tmp_path, **{r"^n = 3": "detector = {run_cap = 50000000}"})  # was: 2.5 GB, then a traceback
    _refused(capsys, path, "agent.detector.run_cap", "at most 4,096", "1.6 GB a state")


def test_detector_memory_over_the_states_seen_is_stated(tmp_path, capsys):
    path = _file(tmp_path, text=BIG_PLAN(8), **{r"^\[task\]": "[agent]\ndetector = {run_cap = 4000}\n[task]",
                                                r"^quick = .*": "quick = { runs = 1, episodes = 50 }"})
    _refused(capsys, path, "agent.detector.run_cap", "may need", "GB", "states seen")


def test_actions_outside_the_action_space_are_refused(tmp_path, capsys):
    path = _file(tmp_path, **{r"^n = 3": "actions = [0, 1, 99]"})  # was: IndexError traceback
    _refused(capsys, path, "agent.actions[2]", "action 99 is not one of the env's 5 actions")


def test_a_goal_walled_in_with_a_random_start_is_refused(tmp_path, capsys):
    # was: exit 0, every episode at -1000, success 0.00, no warning (a fixed start was refused)
    path = _file(tmp_path, **{r"^start = .*": 'start = "random"',
                              r"^add = \[2, 2\].*": "add = [[3, 2], [4, 1], [4, 3]]"})
    _refused(capsys, path, "task.start", "with a random start", "cannot reach the goal in the target world")


def test_a_random_start_in_a_closed_room_is_refused_but_an_open_house_passes(tmp_path, capsys):
    open_house = _file(tmp_path, name="open.toml", **{r"^start = .*": 'start = "random"'})
    assert load_scenario(open_house).start is None
    walled = _file(tmp_path, name="room.toml", **{r"^start = .*": 'start = "random"',
                                                 r"^add = \[2, 2\].*": "add = [[0, 1], [1, 0]]"})
    line = _refused(capsys, walled, "task.start", "4 of ", "(0, 0) facing")
    assert "target world" in line


def test_quick_episodes_are_bounded(tmp_path, capsys):
    path = _file(tmp_path, **{r"^quick = .*": "quick = { runs = 1000, episodes = 100000 }"})  # was: accepted
    _refused(capsys, path, "run.quick", "100,000,000 episodes", f"at most {L.QUICK_MAX_EPISODES}")


def test_quick_steps_are_bounded_by_the_step_limit(tmp_path, capsys):
    path = _file(tmp_path, **{r"^quick = .*": "quick = { runs = 10, episodes = 40 }",
                              r"^start = (.*)": "start = \\1\nmax_steps = 1000000"})
    _refused(capsys, path, "run.quick", "agent steps", "task.max_steps")


def test_quick_caps_the_source_learn_episodes(tmp_path, monkeypatch):
    from seapot import source as source_module
    from seapot.run.headless import run_scenario

    path = _file(tmp_path, **{r"^\[target\]": "[source]\nlearn_episodes = 100000\n\n[target]"})
    sc = load_scenario(path)
    assert sc.source.learn_episodes == 100_000 and sc.quick.learn_episodes == L.QUICK_LEARN_EPISODES
    learned = []
    real = source_module.learn_source

    def spy(env, adapter, episodes, *a, **kw):
        learned.append(episodes)
        return real(env, adapter, 2, *a, **kw)

    monkeypatch.setattr(source_module, "learn_source", spy)
    result = run_scenario(sc, quick=True)  # was: 100,000 source episodes with --quick
    assert learned == [L.QUICK_LEARN_EPISODES]
    assert result.to_dict()["scenario"]["source_learn_episodes"] == L.QUICK_LEARN_EPISODES
    chosen = load_scenario(path, ["run.quick.learn_episodes=7"])
    assert chosen.for_run(True).source.learn_episodes == 7 and chosen.for_run(False) is chosen


def test_quick_learn_episodes_need_source_learning(tmp_path):
    with pytest.raises(ScenarioError, match="only goes with \\[source\\] learn_episodes"):
        load_scenario(_file(tmp_path), ["run.quick.learn_episodes=3"])


def BIG_PLAN(goals: int, side: int = 128) -> str:
    rows = [["."] * side for _ in range(side)]
    marks = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"[: goals + 1]
    for i, ch in enumerate(marks):
        rows[(i * 7) % side][(i * 13) % side] = ch
    plan = ",\n".join('"' + "".join(r) + '"' for r in rows)
    landmarks = ", ".join(f'{c} = "p{c}"' for c in marks)
    targets = ", ".join(f'"p{c}"' for c in marks[1:])
    return (f"[world]\nplan = [\n{plan}\n]\nlandmarks = {{ {landmarks} }}\n[task]\ngoals = [{targets}]\n"
            'start = [0, 0, "east"]\nmax_steps = 200\n[run]\nquick = { runs = 1, episodes = 2 }\n')


def test_a_world_too_large_for_a_quick_run_is_refused_with_its_memory_estimate(tmp_path, capsys):
    path = _file(tmp_path, text=BIG_PLAN(20))  # 128 x 128 cells x 4 headings x 20 goals
    _refused(capsys, path, "task", "a quick run needs about 4.6 GB", "1,310,720 states", "at most 3.0 GB")


# -- events.jsonl: a switch and a cap ----------------------------------------------------------

def test_events_can_be_switched_off_by_the_file_or_the_command(tmp_path, capsys):
    out = tmp_path / "out"
    path = _file(tmp_path, **{r"^\[run\]": "[run]\nevents = false"})
    assert main(["run", "--quick", "--no-progress", "--out", str(out), str(path)]) == 0
    assert not (out / "events.jsonl").exists()
    assert json.loads((out / "results.json").read_text())["events"] is None
    plain = _file(tmp_path, name="plain.toml")
    assert main(["run", "--quick", "--no-progress", "--out", str(out), str(plain)]) == 0
    assert (out / "events.jsonl").stat().st_size > 0
    assert main(["run", "--quick", "--no-progress", "--no-events", "--out", str(out), str(plain)]) == 0
    assert not (out / "events.jsonl").exists()  # and no stale file from the run before
    assert "wrote" in capsys.readouterr().out


def test_events_stop_at_their_cap_with_one_line_and_a_final_record(tmp_path, capsys):
    out = tmp_path / "out"
    path = _file(tmp_path, **{r"^\[run\]": "[run]\nevents_max_mb = 0.02"})
    assert main(["run", "--quick", "--no-progress", "--out", str(out), str(path)]) == 0
    log = out / "events.jsonl"
    lines = log.read_text().splitlines()
    assert log.stat().st_size <= 20_000 + 400
    last = json.loads(lines[-1])
    assert last["kind"] == "events_truncated" and last["dropped"] > 0 and last["written"] == len(lines) - 1
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if "events.jsonl reached its cap of 0.02 MB" in line]
    assert len(notes) == 1
    data = json.loads((out / "results.json").read_text())
    assert data["events"]["truncated"] is True and data["events"]["dropped"] == last["dropped"]


def test_events_max_mb_is_checked(tmp_path):
    with pytest.raises(ScenarioError, match="run.events_max_mb: must be between"):
        load_scenario(_file(tmp_path), ["run.events_max_mb=0"])
    with pytest.raises(ScenarioError, match="run.events: expected true or false"):
        load_scenario(_file(tmp_path), ["run.events=1"])
    assert load_scenario(_file(tmp_path)).run.events_max_mb == L.EVENTS_MAX_MB


# -- the terminal sees no control characters from a file ------------------------------------------

ESC = 'title = "\\u001b]0;owned\\u0007\\u001b[2J\\u001b[31mred\\u202e"'


def test_a_title_with_escape_sequences_is_shown_escaped(tmp_path, capsys):
    path = _file(tmp_path, **{r"^title = .*": ESC})
    assert load_scenario(path).title.startswith("\x1b]0;")  # the file's string is kept as it is
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "\u202e" not in out  # was: sent raw
    assert "\\x1b[31mred" in out
    assert main(["run", "--quick", "--no-progress", "--out", str(tmp_path / "o"), str(path)]) == 0
    captured = capsys.readouterr()
    assert "\x1b" not in captured.out + captured.err
    assert "\x1b" not in (tmp_path / "o" / "summary.txt").read_text()


def test_terminal_safe_and_one_line():
    assert L.terminal_safe("a\x1b[0mb\x9bc\u202ed\x7f") == "a\\x1b[0mb\\x9bc\\u202ed\\x7f"
    assert L.terminal_safe("x\ny", keep_newlines=True) == "x\ny"
    assert L.one_line("a\n  b\r\n\x1b") == "a | b | \\x1b"
    assert len(L.one_line("x" * 10_000)) == L.MESSAGE_MAX_CHARS


def test_an_error_quoting_control_characters_is_one_escaped_line(tmp_path, capsys):
    path = _file(tmp_path, **{r'^goal = "goal"': 'goal = "\\u001b[31mno\\nsuch"'})
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err


def test_default_quick_source_learning_is_shortened_to_fit_the_step_budget(tmp_path, capsys):
    long = {r"^\[target\]": "[source]\nlearn_episodes = 1000\n\n[target]",
            r"^start = (.*)": "start = \\1\nmax_steps = 10000"}
    sc = load_scenario(_file(tmp_path, **long))  # 200 x 10,000 steps would not fit: fewer are learned
    quick_steps = 2 * 5 * 10_000
    assert sc.quick.learn_episodes == (L.QUICK_MAX_STEPS - quick_steps) // 10_000
    given = _file(tmp_path, name="given.toml", **long, **{r"^quick = .*": "quick = { runs = 2, episodes = 5, "
                                                                          "learn_episodes = 200 }"})
    _refused(capsys, given, "run.quick", "200 R-MAX source episodes")  # asked for: refused, not shortened


def test_serve_prints_a_title_with_escape_sequences_escaped(tmp_path, capsys, monkeypatch):
    import web.app

    path = _file(tmp_path, **{r"^title = .*": ESC})

    def start(self, host="127.0.0.1", port=8080, wait=True, **kwargs):
        return f"http://{host}:{port}"

    def sleep(_):
        raise KeyboardInterrupt

    monkeypatch.setattr(web.app.ViewerApp, "start", start)
    monkeypatch.setattr(web.app.ViewerApp, "wait_ready", lambda self: None)
    monkeypatch.setattr("time.sleep", sleep)
    assert main(["serve", str(path), "--port", "0", "--paused"]) == 0
    captured = capsys.readouterr()
    assert "seapot viewer: http://127.0.0.1:0" in captured.out
    assert "\x1b" not in captured.out + captured.err and "\\x1b[31mred" in captured.out  # was: raw
