"""Dyna-Q's real steps in one compiled loop over the env's own tables.

Dyna-Q (`seapot.baselines.dyna_q`) plans in compiled code already; what was left in Python was
the real step around it: the Gymnasium `step`, the driver, the epsilon-greedy choice, the
Q-learning update and the model's count, about 65 us a step on the household. `dyna_steps`
does what `DynaQAgent.act`, the env's `step` and `observe` do, step after step: the choice with
ties broken by the same generator (numba draws from a numpy Generator exactly as numpy does),
the update, the count and its predecessor edge, the first-seen pair, and `planning_steps`
simulated updates from the same block of uniforms. It stops where
`seapot.rmax_loop.learn_steps` stops: before a step that may end the episode, when a block of
the env's draws is used up or the edge list is full; after a step whose pair met a new outcome
with no free slot (Python widens the model and observes it). `seapot.run.compiled` does the
rest, so the episodes are the same, draw for draw (tests/test_compiled_rmax.py).
"""

from __future__ import annotations

import numba
import numpy as np

from seapot.baselines.dyna_q import _plan
from seapot.baselines.shaped_loop import _greedy
from seapot.model import _link, _record
from seapot.rmax_loop import table_step

STOP_PYTHON, STOP_WIDEN = 0, 1  # as in seapot.rmax_loop


@numba.njit(cache=True)
def dyna_steps(s, t_left, nxt, reward, may_end, slip, slips, noisy, n_noise, q, actions, alpha, gamma,
               epsilon, planning_steps, succ, done, count, reward_sum, total, n_slots,
               pred_head, pred_next, pred_pair, pred_slot, n_edges, pairs, n_pairs, rng,
               trace_s, trace_a, trace_r):
    """Take real steps from state `s` until a STOP reason (or `t_left` steps).

    Returns (stop, steps, s, slips used, noise used, edges, observed pairs, pending action,
    pending reward, pending next state); trace_s/a/r[i] are the i-th step's state, action and
    reward. `pairs` has room for every pair.
    """
    a_count = q.shape[1]
    best = np.empty(a_count, np.int64)
    steps, ui, ni = 0, 0, 0
    while steps < t_left:
        if may_end[s] or (slip > 0.0 and ui >= slips.shape[0]) or (noisy and ni >= n_noise) \
                or n_edges >= pred_next.shape[0]:
            break
        if epsilon > 0.0 and rng.random() < epsilon:
            a = actions[rng.integers(0, actions.shape[0])]
        else:
            a = _greedy(q, s, rng, best)
        s2, r, ui, ni = table_step(s, a, nxt, reward, slip, slips, ui, noisy, ni)
        top = q[s2, 0]  # QTable.update, no episode end
        for b in range(1, a_count):
            if q[s2, b] > top:
                top = q[s2, b]
        q[s, a] += alpha * (r + gamma * top - q[s, a])
        first = total[s, a] == 0
        k = _record(succ, done, count, reward_sum, total, n_slots, s, a, r, s2, False)
        if k == -1:  # a new outcome with no free slot: Python records it (the pair is not first)
            return STOP_WIDEN, steps, s, ui, ni, n_edges, n_pairs, a, r, s2
        if first:
            pairs[n_pairs] = s * a_count + a
            n_pairs += 1
        if count[s, a, k] == 1:  # TabularModel._add_edge
            n_edges = _link(pred_head, pred_next, pred_pair, pred_slot, n_edges, s2, s * a_count + a, k)
        if planning_steps:
            _plan(q, succ, done, count, reward_sum, total, n_slots, pairs, n_pairs,
                  rng.random(2 * planning_steps), alpha, gamma)
        trace_s[steps], trace_a[steps], trace_r[steps] = s, a, r
        steps += 1
        s = s2
    return STOP_PYTHON, steps, s, ui, ni, n_edges, n_pairs, -1, 0.0, -1
