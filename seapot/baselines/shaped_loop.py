"""Reward shaping's one-step SARSA steps in one compiled loop over the env's own tables.

RS (`seapot.baselines.reward_shaping`) learns the target from the source policy's advice, tens
of thousands of steps a run, and in Python a step cost about 46 us, most of it the Gymnasium
`step`, the driver and the agent's bookkeeping around two table updates. `shaped_steps` does
what `RewardShapingAgent.act`, the env's `step` and `observe` do, step after step: the
epsilon-greedy choice with ties broken by the same generator (numba draws from a numpy
Generator exactly as numpy does), the pending transition's SARSA step of the potential and of
Q (through its replacing traces, kept in the agent's order) once the next action is known, the slip from the env's own block of draws, the outcome from
`step_tables`. It stops, before acting, where `seapot.rmax_loop.learn_steps` stops (a step that
may end the episode, a block of draws used up); `seapot.run.compiled` does the rest in Python,
so the episodes are the same, draw for draw (tests/test_compiled_rmax.py).
"""

from __future__ import annotations

import numba
import numpy as np

from seapot.rmax_loop import table_step



@numba.njit(cache=True)
def _greedy(q, s, rng, best):
    """`QTable.greedy` without a bias: argmax over the row, ties broken uniformly."""
    top = q[s, 0]
    for a in range(1, q.shape[1]):
        if q[s, a] > top:
            top = q[s, a]
    n = 0
    for a in range(q.shape[1]):
        if q[s, a] >= top - 1e-12:
            best[n] = a
            n += 1
    return best[0] if n == 1 else best[rng.integers(0, n)]


@numba.njit(cache=True)
def _learn(q, phi, source_policy, alpha, beta, gamma, scale, lam, trace_min, pairs, traces, n_live,
           s, a, r, s2, a2):
    """`RewardShapingAgent._learn` for a step that did not end the episode; returns how many
    traces live (`pairs[:n]`, `traces[:n]`, oldest first, as the agent keeps them)."""
    advice = scale if source_policy[s] == a else 0.0
    phi_sa = phi[s, a]
    phi_next = phi[s2, a2]
    phi[s, a] = phi_sa + beta * (-advice + gamma * phi_next - phi_sa)
    if s2 == s and a2 == a:
        phi_next = phi[s, a]
    shaping = gamma * phi_next - phi_sa
    target = r + shaping + gamma * q[s2, a2]
    delta = target - q[s, a]
    if lam == 0.0:  # one-step SARSA
        q[s, a] += alpha * delta
        return n_live
    pair = s * q.shape[1] + a  # `_credit`: replacing traces, then decay and drop the faint
    hit = -1
    for i in range(n_live):
        if pairs[i] == pair:
            hit = i
            break
    if hit >= 0:
        traces[hit] = 1.0
    else:
        pairs[n_live], traces[n_live] = pair, 1.0
        n_live += 1
    step = alpha * delta
    decay = gamma * lam
    flat = q.reshape(-1)
    kept = 0
    for i in range(n_live):
        p = pairs[i]
        flat[p] = flat[p] + step * traces[i]
        t = traces[i] * decay
        if t >= trace_min:
            pairs[kept], traces[kept] = p, t
            kept += 1
    return kept


@numba.njit(cache=True)
def shaped_steps(s, t_left, nxt, reward, may_end, slip, slips, noisy, n_noise, q, phi, actions,
                 source_policy, alpha, beta, gamma, epsilon, scale, lam, trace_min, pairs, traces, n_live,
                 rng, pending, p_s, p_a, p_r, p_s2, trace_s, trace_a, trace_r):
    """Take steps from state `s` until one may end the episode, draws run out, or `t_left`.

    `pending` (p_s, p_a, p_r, p_s2) is the transition awaiting its next action; `pairs[:n_live]`
    and `traces[:n_live]` the live eligibility traces (room for `n_live + t_left`). Returns
    (steps, s, slips used, noise used, pending, p_s, p_a, p_r, p_s2, live traces);
    trace_s/a/r[i] are the i-th step's state, action and reward.
    """
    best = np.empty(q.shape[1], np.int64)
    steps, ui, ni = 0, 0, 0
    while steps < t_left:
        if may_end[s] or (slip > 0.0 and ui >= slips.shape[0]) or (noisy and ni >= n_noise):
            break
        if epsilon > 0.0 and rng.random() < epsilon:
            a = actions[rng.integers(0, actions.shape[0])]
        else:
            a = _greedy(q, s, rng, best)
        if pending:
            n_live = _learn(q, phi, source_policy, alpha, beta, gamma, scale, lam, trace_min, pairs, traces,
                            n_live, p_s, p_a, p_r, p_s2, a)
        s2, r, ui, ni = table_step(s, a, nxt, reward, slip, slips, ui, noisy, ni)
        trace_s[steps], trace_a[steps], trace_r[steps] = s, a, r
        steps += 1
        pending, p_s, p_a, p_r, p_s2 = True, s, a, r, s2
        s = s2
    return steps, s, ui, ni, pending, p_s, p_a, p_r, p_s2, n_live
