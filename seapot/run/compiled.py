"""Whole R-MAX (and reward-shaping) episodes with the steps compiled code can take exactly taken there.

`run_episode(session)` is `RunSession.run_episode` for a run that learns the target with R-MAX
from nothing, with reward shaping's SARSA (`seapot.baselines.shaped_loop`) or with Dyna-Q
(`seapot.baselines.dyna_loop`), on a
voxelhome env (`applies`): between the steps Python must take (the episode's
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
from seapot.baselines.dyna_loop import STOP_WIDEN as DYNA_STOP_WIDEN
from seapot.baselines.dyna_loop import dyna_steps
from seapot.baselines.dyna_q import DynaQAgent
from seapot.baselines.reward_shaping import RewardShapingAgent
from seapot.baselines.shaped_loop import shaped_steps
from seapot.events import StepTaken
from seapot.rmax import RMaxAgent
from seapot.rmax_loop import STOP_WIDEN, learn_steps


def applies(session) -> bool:
    """Whether `run_episode` may run this session's next episode."""
    agent, driver = session.agent, session.driver
    env = session.env.unwrapped
    return (getattr(agent, "compiled_learning", False) and _kind(agent) is not None
            and hasattr(env, "step_tables") and isinstance(driver.adapter, InfoStateAdapter)
            and driver._fails is None and not session.schedule.pending)


def _kind(agent) -> str | None:
    """Which compiled loop takes the agent's steps: R-MAX's, shaped SARSA's, Dyna-Q's, or none."""
    if isinstance(getattr(agent, "learner", None), RMaxAgent):
        return "rmax"
    if isinstance(agent, RewardShapingAgent):
        return "shaped"
    if isinstance(agent, DynaQAgent):
        return "dyna"
    return None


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
    ready = _tables(session)
    if ready is not None:
        _LOOPS[_kind(session.agent)](*ready)


def _rmax_steps(driver, env, agent, t_left, tables, draws) -> None:
    """R-MAX's steps (`seapot.rmax_loop`)."""
    (nxt, reward, ends), (slips, noise) = tables, draws
    learner: RMaxAgent = agent.learner
    model, sweeper, cfg = learner.model, learner.sweeper, learner.config
    may_end = ends.any(axis=1)  # states from which some action may end the episode
    if model.n_edges >= model.pred_next.shape[0]:
        model.grow_edges()  # only room: the edges and the order of their use are unchanged
    trace_s, trace_a, trace_r = _traces(t_left)
    arrays = learner.arrays
    (stop, steps, s, ui, ni, n_edges, size, _, last_backups, backups, a, r, s2) = learn_steps(
        int(driver.state), t_left, nxt, reward, may_end, float(env.slip), slips, 0, env.sensor_noise != 0.0,
        noise.shape[0], 0, model.succ, model.done, model.count, model.reward_sum, model.total, model.n_slots,
        model.pred_head, model.pred_next, model.pred_pair, model.pred_slot, model.n_edges,
        learner.known, learner.allowed, learner.pinned, learner.terminal_bonus, arrays.cont, arrays.rsa,
        learner.value, sweeper.propagated, sweeper.heap, sweeper.pos, sweeper.key, sweeper.size,
        cfg.gamma, sweeper.threshold, cfg.replan_budget, cfg.m, cfg.update_known, cfg.refresh == "doubling",
        agent.rng, trace_s, trace_a, trace_r)
    model.n_edges, sweeper.size = int(n_edges), int(size)
    sweeper.backups += int(backups)
    if steps:
        learner.last_backups = int(last_backups)
    pending = stop == STOP_WIDEN
    env.advance(s2 if pending else s, steps + pending, ui, ni)
    _replay(driver, trace_s, trace_a, trace_r, steps, s)
    if pending:  # the step was taken: the model widens in Python, which observes it
        learner.observe(int(s), int(a), float(r), int(s2), False)
        _account(driver, int(s), int(a), float(r), int(s2))


def _shaped_steps(driver, env, agent, t_left, tables, draws) -> None:
    """Reward shaping's SARSA (`seapot.baselines.shaped_loop`)."""
    (nxt, reward, ends), (slips, noise) = tables, draws
    trace_s, trace_a, trace_r = _traces(t_left)
    cfg, pending = agent.config, agent.pending
    p_s, p_a, p_r, p_s2 = pending if pending is not None else (0, 0, 0.0, 0)
    n_live = agent.trace_pairs.size
    pairs = np.zeros(n_live + t_left + 1, np.int64)
    traces = np.zeros(n_live + t_left + 1)
    pairs[:n_live], traces[:n_live] = agent.trace_pairs, agent.traces
    steps, s, ui, ni, has, p_s, p_a, p_r, p_s2, n_live = shaped_steps(
        int(driver.state), t_left, nxt, reward, ends.any(axis=1), float(env.slip), slips,
        env.sensor_noise != 0.0, noise.shape[0], agent.table.q, agent.phi, agent.table.actions,
        agent.source_policy, cfg.alpha, cfg.beta, cfg.gamma, cfg.epsilon, cfg.scale, cfg.lam, cfg.trace_min,
        pairs, traces, n_live, agent.rng, pending is not None, p_s, p_a, p_r, p_s2, trace_s, trace_a, trace_r)
    agent.pending = (int(p_s), int(p_a), float(p_r), int(p_s2)) if has else None
    agent.trace_pairs, agent.traces = pairs[:n_live].copy(), traces[:n_live].copy()
    env.advance(s, steps, ui, ni)
    _replay(driver, trace_s, trace_a, trace_r, steps, s)


def _dyna_steps(driver, env, agent, t_left, tables, draws) -> None:
    """Dyna-Q's real steps (`seapot.baselines.dyna_loop`)."""
    (nxt, reward, ends), (slips, noise) = tables, draws
    m, cfg = agent.model, agent.config
    if m.n_edges >= m.pred_next.shape[0]:
        m.grow_edges()  # only room: the edges and the order of their use are unchanged
    while agent.pairs.size < agent.n_pairs + t_left:  # room for a new pair every step
        agent.pairs = np.concatenate([agent.pairs, np.zeros_like(agent.pairs)])
    trace_s, trace_a, trace_r = _traces(t_left)
    stop, steps, s, ui, ni, n_edges, n_pairs, a, r, s2 = dyna_steps(
        int(driver.state), t_left, nxt, reward, ends.any(axis=1), float(env.slip), slips,
        env.sensor_noise != 0.0, noise.shape[0], agent.table.q, agent.table.actions, cfg.alpha, cfg.gamma,
        cfg.epsilon, cfg.planning_steps, m.succ, m.done, m.count, m.reward_sum, m.total, m.n_slots,
        m.pred_head, m.pred_next, m.pred_pair, m.pred_slot, m.n_edges, agent.pairs, agent.n_pairs,
        agent.rng, trace_s, trace_a, trace_r)
    m.n_edges, agent.n_pairs = int(n_edges), int(n_pairs)
    pending = stop == DYNA_STOP_WIDEN
    env.advance(s2 if pending else s, steps + pending, ui, ni)
    _replay(driver, trace_s, trace_a, trace_r, steps, s)
    if pending:  # Q was updated; the model widens in Python, which counts and plans
        agent.model_step(int(s), int(a), float(r), int(s2), False)
        _account(driver, int(s), int(a), float(r), int(s2))


_LOOPS = {"rmax": _rmax_steps, "shaped": _shaped_steps, "dyna": _dyna_steps}


def _tables(session):
    """(driver, env, agent, steps the loop may take, the env's tables, its draws ahead), or
    None when only the step that truncates is left (that one is Python's)."""
    driver, env = session.driver, session.env.unwrapped
    t_left = env.max_steps - env.steps - 1
    if t_left <= 0:
        return None
    return driver, env, session.agent, t_left, env.step_tables(), env.random_ahead()


def _traces(t_left: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Room for the states, actions and rewards of up to `t_left` compiled steps."""
    return np.empty(t_left, np.int64), np.empty(t_left, np.int64), np.empty(t_left, np.float64)


def _replay(driver, trace_s, trace_a, trace_r, steps: int, s: int) -> None:
    """The driver's part of `steps` compiled steps, in order (the last one ended in `s`)."""
    nexts = np.append(trace_s[1:steps], s)
    for i in range(steps):
        _account(driver, int(trace_s[i]), int(trace_a[i]), float(trace_r[i]), int(nexts[i]))


def _account(driver, s: int, a: int, r: float, s2: int) -> None:
    """What `Driver.step` does after a step that did not end the episode."""
    driver.total_reward += r
    if driver.bus.active:
        driver.bus.emit(StepTaken(driver.episode, driver.t, s, a, s2, r, driver.agent.mode))
    driver.t += 1
    driver.state = s2
