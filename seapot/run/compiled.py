"""Whole R-MAX episodes with the steps compiled code can take exactly taken there.

`run_episode(session)` is `RunSession.run_episode` for a run that learns the target with R-MAX
from nothing on a voxelhome env (`applies`): between the steps Python must take (the episode's
start, any step that may end it, a step needing a new block of draws, a model that must widen),
`seapot.rmax_loop.learn_steps` takes the others, and this module then does what the driver, the
env and the agent would have done for them: the driver's totals and one `StepTaken` per step, in
order, the env's pose, step count and used draws (`advance`), the agent's sweeping queue and
counters. The episodes, the events and the agent's final state are those of the Python loop,
bit for bit (tests/test_compiled_rmax.py); only faster.
"""

from __future__ import annotations

import numpy as np

from seapot.adapter import InfoStateAdapter
from seapot.events import StepTaken
from seapot.rmax import RMaxAgent
from seapot.rmax_loop import STOP_WIDEN, learn_steps


def applies(session) -> bool:
    """Whether `run_episode` may run this session's next episode."""
    agent, driver = session.agent, session.driver
    env = session.env.unwrapped
    return (getattr(agent, "compiled_learning", False) and isinstance(getattr(agent, "learner", None), RMaxAgent)
            and hasattr(env, "step_tables") and isinstance(driver.adapter, InfoStateAdapter)
            and driver._fails is None and not session.schedule.pending)


def run_episode(session) -> tuple[float, int, bool]:
    """One whole episode (as `RunSession.run_episode`): compiled steps, then Python's."""
    driver = session.driver
    driver.reset()
    while True:
        _compiled_steps(session)
        result = session.step()  # the step the loop left to Python
        if driver.done:
            return driver.total_reward, driver.t, result.terminated


def _compiled_steps(session) -> None:
    driver, env = session.driver, session.env.unwrapped
    learner: RMaxAgent = session.agent.learner
    model, sweeper, cfg = learner.model, learner.sweeper, learner.config
    t_left = env.max_steps - env.steps - 1  # the step that truncates is Python's
    if t_left <= 0:
        return
    nxt, reward, ends = env.step_tables()
    may_end = ends.any(axis=1)  # states from which some action may end the episode
    slips, noise = env.random_ahead()
    if model.n_edges >= model.pred_next.shape[0]:
        model.grow_edges()  # only room: the edges and the order of their use are unchanged
    trace_s = np.empty(t_left, np.int64)
    trace_a = np.empty(t_left, np.int64)
    trace_r = np.empty(t_left, np.float64)
    arrays = learner.arrays
    (stop, steps, s, ui, ni, n_edges, size, _, last_backups, backups, a, r, s2) = learn_steps(
        int(driver.state), t_left, nxt, reward, may_end, float(env.slip), slips, 0, env.sensor_noise != 0.0,
        noise.shape[0], 0, model.succ, model.done, model.count, model.reward_sum, model.total, model.n_slots,
        model.pred_head, model.pred_next, model.pred_pair, model.pred_slot, model.n_edges,
        learner.known, learner.allowed, learner.pinned, learner.terminal_bonus, arrays.cont, arrays.rsa,
        learner.value, sweeper.propagated, sweeper.heap, sweeper.pos, sweeper.key, sweeper.size,
        cfg.gamma, sweeper.threshold, cfg.replan_budget, cfg.m, cfg.update_known, cfg.refresh == "doubling",
        session.agent.rng,
        trace_s, trace_a, trace_r)
    model.n_edges, sweeper.size = int(n_edges), int(size)
    sweeper.backups += int(backups)
    if steps:
        learner.last_backups = int(last_backups)
    pending = stop == STOP_WIDEN
    env.advance(s2 if pending else s, steps + pending, ui, ni)
    nexts = np.append(trace_s[1:steps], s)
    for i in range(steps):
        _account(driver, int(trace_s[i]), int(trace_a[i]), float(trace_r[i]), int(nexts[i]))
    if pending:  # the step was taken: the model widens in Python, which observes it
        learner.observe(int(s), int(a), float(r), int(s2), False)
        _account(driver, int(s), int(a), float(r), int(s2))


def _account(driver, s: int, a: int, r: float, s2: int) -> None:
    """What `Driver.step` does after a step that did not end the episode."""
    driver.total_reward += r
    if driver.bus.active:
        driver.bus.emit(StepTaken(driver.episode, driver.t, s, a, s2, r, driver.agent.mode))
    driver.t += 1
    driver.state = s2
