"""R-MAX learning steps in one compiled loop over the env's own tables.

Learning the target from nothing (the paper's "no transfer" baseline) takes hundreds of
thousands of steps, and in Python each step paid for a Gymnasium `step` (an observation dict,
a sensor reading), the driver, an event and R-MAX's bookkeeping: about 90 us on the
Minecraft-like house against the 30 us its replanning needs. `learn_steps` does what
`RMaxAgent.act`, the env's `step` and `RMaxAgent.observe` do, step after step, in compiled code:
the action from the same greedy choice with ties broken by the same generator (numba draws from
a numpy Generator exactly as numpy does), the slip from the env's own block of draws
(`random_ahead`), the outcome from `step_tables`, the model update, the newly known pair's
refresh and the prioritised sweeping. It stops, before acting, at any step it cannot take
exactly so: one that may end the episode (the env's info and the driver's verdict are Python's),
one needing a new block of draws, or one whose edge list is full; and after acting, when the
model must widen. `seapot.run.compiled` runs the rest in Python, so the episodes are the same,
draw for draw (tests/test_compiled_rmax.py).
"""

from __future__ import annotations

import numba
import numpy as np

from seapot import planning
from seapot.model import _link, _record
from seapot.rmax import _best_actions, _refresh_due, _refresh_pair

# Why `learn_steps` stopped.
STOP_PYTHON = 0  # the next step is Python's (it may end the episode, or needs draws or edges)
STOP_WIDEN = 1  # the step was taken but the model needs another outcome slot: finish it in Python
STOP_NO_ACTION = 2  # no allowed action here: Python raises what `act` raises
TURN_LEFT, TURN_RIGHT = 1, 2


@numba.njit(cache=True)
def table_step(s, a, nxt, reward, slip, slips, ui, noisy, ni):
    """The env's `step` of action a in state s from its tables and its blocks of draws: the
    slip turns left or right (as `VoxelHomeEnv.step` draws it), a noisy sensor uses a draw.
    Returns (next state, reward, slip draws used, noise draws used)."""
    act = a
    if slip > 0.0:
        u = slips[ui]
        ui += 1
        if u < slip:
            act = TURN_LEFT if u < 0.5 * slip else TURN_RIGHT
    if noisy:
        ni += 1
    return nxt[s, act], reward[s, act], ui, ni


@numba.njit(cache=True)
def learn_steps(s, t_left, nxt, reward, may_end, slip, slips, ui, noisy, n_noise, ni,
                succ, done, count, reward_sum, total, n_slots,
                pred_head, pred_next, pred_pair, pred_slot, n_edges,
                known, allowed, pinned, bonus, cont, rsa, value, propagated,
                heap, pos, key, size, gamma, threshold, budget, m, update_known, doubling, rng,
                trace_s, trace_a, trace_r):
    """Take learning steps from state `s` until one of the STOP reasons (or `t_left` steps).

    Returns (stop, steps, s, ui, ni, n_edges, size, newly known, last backups, backups,
    pending action, pending reward, pending next state). trace_s/a/r[i] are the i-th step's
    state, action and reward (its next state is trace_s[i + 1], or the returned `s`).
    """
    a_count = succ.shape[1]
    steps, newly, last_backups, backups = 0, 0, 0, 0
    while steps < t_left:
        if may_end[s] or (slip > 0.0 and ui >= slips.shape[0]) or (noisy and ni >= n_noise) \
                or n_edges >= pred_next.shape[0]:
            break
        best, n_best = _best_actions(succ, cont, rsa, value, s, gamma)
        if n_best == 0:
            return STOP_NO_ACTION, steps, s, ui, ni, n_edges, size, newly, last_backups, backups, -1, 0.0, -1
        a = best[0] if n_best == 1 else best[rng.integers(0, n_best)]
        s2, r, ui, ni = table_step(s, a, nxt, reward, slip, slips, ui, noisy, ni)
        k = _record(succ, done, count, reward_sum, total, n_slots, s, a, r, s2, False)
        if k == -1:  # a new outcome with no free slot: Python widens the model and observes it
            return STOP_WIDEN, steps, s, ui, ni, n_edges, size, newly, last_backups, backups, a, r, s2
        trace_s[steps], trace_a[steps], trace_r[steps] = s, a, r
        steps += 1
        if count[s, a, k] == 1:  # TabularModel._add_edge
            n_edges = _link(pred_head, pred_next, pred_pair, pred_slot, n_edges, s2, s * a_count + a, k)
        last_backups = 0
        if total[s, a] >= m and (not known[s, a] or (
                update_known and _refresh_due(total[s, a], count[s, a, k] == 1, m, doubling))):
            if not known[s, a]:
                known[s, a] = True
                newly += 1
            _refresh_pair(succ, done, count, reward_sum, total, allowed, pinned, bonus, cont, rsa, s, a)
            size = planning._heap_push(heap, pos, key, size, s, np.inf)
            size, last_backups = planning._ps_run(succ, cont, rsa, value, propagated, pinned, pred_head, pred_next,
                                                  pred_pair, pred_slot, heap, pos, key, size, gamma, threshold,
                                                  budget)
            backups += last_backups
        s = s2
    return STOP_PYTHON, steps, s, ui, ni, n_edges, size, newly, last_backups, backups, -1, 0.0, -1
