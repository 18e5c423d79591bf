"""R-MAX from nothing stepped in compiled code (seapot.rmax_loop, seapot.run.compiled) is the
Python loop, bit for bit: the same episodes, the same events in the same order, the same agent,
model, sweeping queue and generators at the end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seapot.events import EventBus
from seapot.run import compiled
from seapot.run.session import start_run
from seapot.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _run(path: str, use_compiled: bool, episodes: int, method: str = "rmax", params=None):
    bus = EventBus()
    events = []
    bus.subscribe(events.append)
    session = start_run(load_scenario(ROOT / path), method, params, run=1, bus=bus)
    session.compiled = use_compiled
    results = [session.run_episode() for _ in range(episodes)]
    learner, env = session.agent.learner, session.env.unwrapped
    model, sweeper = learner.model, learner.sweeper
    state = {
        "value": learner.value, "known": learner.known, "cont": learner.arrays.cont, "rsa": learner.arrays.rsa,
        "succ": model.succ, "count": model.count, "reward_sum": model.reward_sum, "total": model.total,
        "head": model.pred_head, "edges": model.pred_next[:model.n_edges], "pairs": model.pred_pair[:model.n_edges],
        "slots": model.pred_slot[:model.n_edges], "propagated": sweeper.propagated,
        "heap": sweeper.heap[:sweeper.size], "key": sweeper.key[:sweeper.size], "pos": sweeper.pos,
        "counters": np.array([sweeper.size, sweeper.backups, learner.last_backups, env.state, env.steps, env._ui,
                              env._ni]),
    }
    rngs = (repr(session.agent.rng.bit_generator.state), repr(env.np_random.bit_generator.state))
    return results, events, state, rngs, session


class _Outs(list):
    """Item `index` of what each call of a compiled loop returns (its stop reason, its steps)."""

    def __init__(self, monkeypatch, index: int, loop: str = "learn_steps") -> None:
        super().__init__()
        real = getattr(compiled, loop)

        def spy(*args):
            out = real(*args)
            self.append(int(out[index]))
            return out

        monkeypatch.setattr(compiled, loop, spy)


def _same_runs(ours, theirs) -> None:
    """Two runs' episodes, events, arrays (item 2, by name) and generators (item 3) are equal."""
    assert ours[0] == theirs[0]
    assert len(ours[1]) == len(theirs[1]) and ours[1] == theirs[1]
    for name, value in theirs[2].items():
        assert np.array_equal(ours[2][name], value), name
    assert ours[3] == theirs[3]


@pytest.mark.parametrize("path, episodes", [
    ("scenarios/houses/household.toml", 4),  # pick and place, episodes cut at the step limit
    ("scenarios/houses/minecraft.toml", 3),  # navigation, episodes reach the goal
    ("scenarios/14_malmo_cliff_walking.toml", 6),  # a mission's ends and lava
])
def test_compiled_steps_make_the_python_loops_episodes(path, episodes, monkeypatch):
    stops = _Outs(monkeypatch, 0)
    ours = _run(path, True, episodes)
    assert compiled.applies(ours[4]) and len(stops) > 0
    _same_runs(ours, _run(path, False, episodes))
    if "household" in path:
        assert compiled.STOP_WIDEN in stops  # a pair met a new outcome inside the compiled loop


def test_compiled_steps_refresh_known_pairs_as_python_does_at_every_visit(monkeypatch):
    """The default refreshes a known pair when its count doubles; "every" visit is the same loop."""
    path, params = "scenarios/houses/household.toml", {"refresh": "every"}
    ours, theirs = _run(path, True, 2, params=params), _run(path, False, 2, params=params)
    assert ours[0] == theirs[0] and ours[1] == theirs[1] and ours[3] == theirs[3]
    for name, value in theirs[2].items():
        assert np.array_equal(ours[2][name], value), name


def test_most_steps_are_compiled_and_the_edge_list_grows_as_before(monkeypatch):
    taken = _Outs(monkeypatch, 1)
    results, _, state, _, session = _run("scenarios/houses/household.toml", True, 3)
    steps = sum(r[1] for r in results)
    assert sum(taken) > 0.9 * steps
    assert session.agent.learner.model.pred_next.shape[0] > 1024  # grown (by grow_edges, ahead of the loop)


def test_a_run_with_scripted_edits_or_another_method_steps_in_python():
    session = start_run(load_scenario(ROOT / "scenarios/07_obstacle_dropped_mid_episode.toml"), "rmax", None, run=0)
    assert not compiled.applies(session)  # its edit is still to come
    session = start_run(load_scenario(ROOT / "scenarios/houses/household.toml"), "seapot", None, run=0)
    assert not compiled.applies(session)


def _run_shaped(path: str, use_compiled: bool, episodes: int, params=None):
    bus = EventBus()
    events = []
    bus.subscribe(events.append)
    session = start_run(load_scenario(ROOT / path), "rs", params, run=1, bus=bus)
    session.compiled = use_compiled
    results = [session.run_episode() for _ in range(episodes)]
    agent, env = session.agent, session.env.unwrapped
    state = {"q": agent.table.q, "phi": agent.phi,
             "counters": np.array([env.state, env.steps, env._ui, env._ni])}
    rngs = (repr(agent.rng.bit_generator.state), repr(env.np_random.bit_generator.state))
    return results, events, state, rngs, session, agent.pending


@pytest.mark.parametrize("path, episodes, params", [
    ("scenarios/houses/household.toml", 3, None),  # pick and place, episodes cut at the step limit
    ("scenarios/houses/minecraft.toml", 2, None),  # navigation
    ("scenarios/houses/household.toml", 3, {"lam": 0.9}),  # replacing traces
])
def test_compiled_reward_shaping_makes_the_python_loops_episodes(path, episodes, params, monkeypatch):
    steps = _Outs(monkeypatch, 0, "shaped_steps")
    ours = _run_shaped(path, True, episodes, params)
    assert compiled.applies(ours[4]) and sum(steps) > 0.9 * sum(r[1] for r in ours[0])
    theirs = _run_shaped(path, False, episodes, params)
    _same_runs(ours, theirs)
    assert ours[5] == theirs[5]
    agent, other = ours[4].agent, theirs[4].agent
    assert np.array_equal(agent.trace_pairs, other.trace_pairs) and np.array_equal(agent.traces, other.traces)


def _run_dyna(path: str, use_compiled: bool, episodes: int, capacity: int | None = None):
    from seapot.model import TabularModel

    bus = EventBus()
    events = []
    bus.subscribe(events.append)
    session = start_run(load_scenario(ROOT / path), "dyna-q", None, run=1, bus=bus)
    session.compiled = use_compiled
    if capacity is not None:  # room for fewer outcomes a pair: the model widens as it learns
        m = session.agent.model
        session.agent.model = TabularModel(m.n_states, m.n_actions, capacity=capacity)
    results = [session.run_episode() for _ in range(episodes)]
    agent, env = session.agent, session.env.unwrapped
    m = agent.model
    state = {"q": agent.table.q, "succ": m.succ, "done": m.done, "count": m.count, "reward_sum": m.reward_sum,
             "total": m.total, "n_slots": m.n_slots, "head": m.pred_head, "edges": m.pred_next[:m.n_edges],
             "edge_pairs": m.pred_pair[:m.n_edges], "slots": m.pred_slot[:m.n_edges],
             "pairs": agent.pairs[:agent.n_pairs], "counters": np.array([env.state, env.steps, env._ui, env._ni])}
    rngs = (repr(agent.rng.bit_generator.state), repr(env.np_random.bit_generator.state))
    return results, events, state, rngs, session


@pytest.mark.parametrize("path, episodes, capacity", [
    ("scenarios/houses/household.toml", 2, None),  # pick and place, episodes cut at the step limit
    ("scenarios/houses/minecraft.toml", 2, None),  # navigation
    ("scenarios/houses/household.toml", 2, 1),  # a model that must widen
])
def test_compiled_dyna_q_makes_the_python_loops_episodes(path, episodes, capacity, monkeypatch):
    stops = _Outs(monkeypatch, 0, "dyna_steps")
    ours = _run_dyna(path, True, episodes, capacity)
    assert compiled.applies(ours[4]) and stops
    _same_runs(ours, _run_dyna(path, False, episodes, capacity))
    if capacity:
        assert 1 in stops  # a pair met a new outcome inside the compiled loop: Python widened the model
