"""Scripted events during a run: when they apply, waiting for the agent, moving the item."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from seapot.driver import Driver
from seapot.events import EventBus, EventRecorder
from seapot.run.session import EventSchedule, ScenarioEventWarning, start_run
from seapot.scenario import load_scenario_text


class Scripted:
    """An agent that plays a fixed list of actions, then turns left for ever."""

    name, mode = "scripted", "source"

    def __init__(self, actions=()) -> None:
        self.actions = list(actions)
        self.t = 0

    def begin_episode(self, state, features, episode) -> None:
        self.t = 0

    def act(self, state) -> int:
        a = self.actions[self.t] if self.t < len(self.actions) else 1
        self.t += 1
        return a

    def observe(self, *args) -> None:
        pass


def _scenario(extra: str, task: str = 'goal = "study"', episodes: int = 3):
    return load_scenario_text(textwrap.dedent(f"""
        [world]
        house = "household"
        slip = 0.0
        sensor_noise = 0.0
        [task]
        {task}
        start = [2, 7, "east"]
        max_steps = 20
        [run]
        episodes = {episodes}
    """) + textwrap.dedent(extra))


def _drive(sc, agent, steps: int, probe):
    """Step a driver with the scenario's schedule; `probe(driver)` before every step."""
    env = sc.make_env()
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    driver = Driver(env, agent, bus=bus, seed=0)
    schedule = EventSchedule(sc.events, bus)
    seen = []
    for _ in range(steps):
        schedule.apply_due(driver)
        seen.append(probe(driver))
        driver.step()
    return rec, seen, driver, env


def test_an_event_applies_after_k_actions_of_its_episode():
    sc = _scenario("[[events]]\nepisode = 1\nstep = 3\nadd = [8, 2]\n")
    rec, seen, _, env = _drive(sc, Scripted(), 45, lambda d: (d.episode, d.t, d.done,
                                                               d.env.unwrapped.world.is_blocked(8, 2)))
    # Before the action with index 3 of episode 1 the box is there; never before.
    blocked = [(ep, t) for ep, t, done, b in seen if b and not done]
    assert blocked[0] == (1, 3)
    assert not any(b for ep, t, done, b in seen if (ep, t) < (1, 3) and not done)
    (applied,) = rec.of("scenario_event")
    assert (applied.episode, applied.step, applied.waited) == (1, 3, 0)
    assert applied.to_dict()["cells"] == [[8, 2]]


def test_step_zero_applies_before_the_episode_starts():
    sc = _scenario("[[events]]\nepisode = 1\nadd = [3, 7]\n")  # right in front of the start
    rec, seen, _, _ = _drive(sc, Scripted([0]), 22, lambda d: d.env.unwrapped.cell)
    steps = rec.of("step")
    first_of_episode_1 = next(e for e in steps if e.episode == 1)
    assert first_of_episode_1.state == first_of_episode_1.next_state  # forward was blocked
    assert next(e for e in steps if e.episode == 0).state != next(e for e in steps if e.episode == 0).next_state


def test_an_event_whose_step_never_comes_applies_when_the_episode_ends():
    sc = _scenario("[[events]]\nepisode = 0\nstep = 500\nadd = [8, 2]\n")
    rec, *_ = _drive(sc, Scripted(), 25, lambda d: None)
    (applied,) = rec.of("scenario_event")
    assert (applied.episode, applied.step) == (1, 0)  # max_steps is 20
    assert (applied.scheduled_episode, applied.scheduled_step) == (0, 500)


def test_an_event_on_the_agent_waits_until_it_steps_off():
    # Turn, turn (now facing west, still on the start cell), forward, forward.
    sc = _scenario("[[events]]\nepisode = 0\nstep = 1\nadd = [2, 7]\n"
                   "[[events]]\nepisode = 0\nstep = 1\nadd = [8, 2]\n", episodes=1)
    rec, seen, _, env = _drive(sc, Scripted([1, 1, 0, 0]), 6, lambda d: d.env.unwrapped.world.is_blocked(8, 2))
    first, second = rec.of("scenario_event")
    assert (first.index, first.step, first.waited) == (0, 3, 2)
    assert (second.index, second.step, second.waited) == (1, 3, 2)  # later events wait behind it
    assert seen == [False, False, False, True, True, True]
    assert env.unwrapped.world.is_blocked(2, 7)


def test_an_edit_the_world_refuses_at_run_time_is_skipped_with_a_warning():
    sc = _scenario("[[events]]\nepisode = 0\nstep = 2\nadd = [[8, 1], [8, 2]]\n")
    env = sc.make_env()
    world = env.unwrapped.world
    driver = Driver(env, Scripted(), seed=0)
    schedule = EventSchedule(sc.events)
    driver.step()
    world.place(8, 2, "sofa")  # someone (a viewer user) got there first
    driver.step()
    with pytest.warns(ScenarioEventWarning, match=r"events\[0\] .* skipped: .*holds sofa"):
        (applied,) = schedule.apply_due(driver)
    assert "holds sofa" in applied.skipped
    assert not world.is_blocked(8, 1)  # all of the event or none of it


PICK = 'kind = "pick_and_place"\nfrom = "kitchen"\nto = "study"'


def test_moving_the_item_mid_episode_moves_it_now_and_for_later_episodes():
    sc = _scenario("[[events]]\nepisode = 0\nstep = 2\nmove_item = \"bedroom\"\n", task=PICK)
    rec, seen, driver, env = _drive(sc, Scripted(), 25, lambda d: d.env.unwrapped.item_cell())
    assert seen[:2] == [(0, 0), (0, 0)] and seen[2] == (9, 0)
    assert seen[-1] == (9, 0)  # the next episode starts with the cup in the bedroom
    steps = rec.of("step")
    u = env.unwrapped
    assert u.decode(steps[2].state)[2] == u.places.index("bedroom")  # the agent acted from the new state


def test_moving_a_carried_item_only_changes_later_episodes():
    sc = load_scenario_text(textwrap.dedent("""
        [world]
        house = "household"
        slip = 0.0
        [task]
        kind = "pick_and_place"
        from = "kitchen"
        to = "study"
        start = [0, 0, "east"]
        max_steps = 10
        [[events]]
        episode = 0
        step = 2
        move_item = "bedroom"
    """))
    rec, seen, driver, env = _drive(sc, Scripted([3]), 15, lambda d: (d.env.unwrapped.p, d.env.unwrapped.item_cell()))
    held = env.unwrapped.held
    assert seen[1][0] == held and seen[2][0] == held  # picked up at step 1, still carried
    assert seen[-1][1] == (9, 0)


def test_a_run_session_is_what_the_viewer_steps():
    sc = _scenario("[[events]]\nepisode = 0\nstep = 4\nadd = [8, 2]\n[agent]\nmethod = \"source\"\n")
    session = start_run(sc)
    rec = EventRecorder()
    session.bus.subscribe(rec)
    for _ in range(6):
        session.step()
    assert rec.of("scenario_event") and session.env.unwrapped.world.is_blocked(8, 2)
    assert session.driver.episode == 0 and np.isfinite(session.driver.total_reward)


def test_calling_apply_due_twice_before_a_step_changes_nothing():
    sc = _scenario("[[events]]\nepisode = 0\nstep = 1\nadd = [2, 7]\n", episodes=1)
    env = sc.make_env()
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    driver = Driver(env, Scripted([1, 1, 0, 0]), bus=bus, seed=0)
    schedule = EventSchedule(sc.events, bus)
    for _ in range(5):
        schedule.apply_due(driver)
        schedule.apply_due(driver)  # a viewer may ask again before stepping
        driver.step()
    (applied,) = rec.of("scenario_event")
    assert (applied.step, applied.waited) == (3, 2)


def test_waiting_is_counted_in_steps_across_an_episode_end():
    # The agent never leaves the start cell: the event waits out episode 0 (20 steps).
    sc = _scenario("[[events]]\nepisode = 0\nstep = 5\nadd = [2, 7]\n[[events]]\nepisode = 0\nstep = 6\n"
                   "remove = [2, 7]\n", episodes=2)
    rec, *_ = _drive(sc, Scripted(), 22, lambda d: None)
    add, remove = rec.of("scenario_event")
    assert (add.episode, add.step, add.waited) == (1, 0, 15)
    assert (remove.episode, remove.step, remove.waited) == (1, 0, 14)


def test_events_describe_themselves():
    from seapot.events import ChangeDetected, EpisodeEnded, SubspaceExtracted

    where = lambda s: f"<{s}>"  # noqa: E731
    assert ChangeDetected(0, 3, 7, 0.91, "bocpd").describe(where) == "change detected at <7> (bocpd, probability 0.91)"
    sub = SubspaceExtracted(0, 3, 2, 7, 3, (7, 8), (9,), (9,), (-4.0,))
    assert sub.describe(where) == "sub-space 2: n = 3, 2 closure states, 1 frontier states; best local goals: <9> (-4.0)"
    assert EpisodeEnded(4, 50, -12.0, True).describe() == "episode 4 ended: reward -12, success"
