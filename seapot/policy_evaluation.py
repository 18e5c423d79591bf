"""Exact evaluation of a fixed policy: its start distribution and the moments of its return.

For a fixed policy the return over at most H steps has a mean and a second moment that follow
the same backward recursion as policy evaluation, from the task's true model and its start
distribution (voxelhome draws a random start cell, heading and task variables on every reset).
Bayesian policy reuse's library scores its policies with it, and running scores with it the
policy an agent ended with ("how good is the final policy"); it is neither's, so it is here.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from seapot.envs.contract import contract
from seapot.mdp import TabularMDP


def start_distribution(env: Any, samples: int = 4096, seed: int = 0) -> np.ndarray:
    """The env's start-state distribution, estimated from `samples` seeded resets.

    Resets `env` (pass one that is not in use). Works for any env whose reset reports the
    state index (`info["state"]`, voxelhome) or whose observation is it (toy-text envs).
    """
    terms = contract(env)
    adapter = terms.adapter()
    counts = np.zeros(terms.n_states)
    rng = np.random.default_rng(seed)
    for s in rng.integers(2**31 - 1, size=samples):
        obs, info = env.reset(seed=int(s))
        counts[adapter.state(obs, info)] += 1
    return counts / counts.sum()


def return_moments(mdp: TabularMDP, policy: np.ndarray, start: np.ndarray, horizon: int) -> tuple[float, float]:
    """Mean and standard deviation of a deterministic policy's undiscounted return.

    The return is the sum of rewards until a terminal transition or `horizon` steps (the
    episode's time limit), with the start state drawn from `start`.
    """
    s_idx = np.arange(mdp.n_states)
    pol = np.asarray(policy, dtype=np.int64)
    nxt = np.ascontiguousarray(mdp.next_state[s_idx, pol])
    prob = np.ascontiguousarray(mdp.prob[s_idx, pol])
    rew = np.ascontiguousarray(mdp.reward[s_idx, pol])
    cont = np.ascontiguousarray(np.where(mdp.done[s_idx, pol], 0.0, 1.0))
    m1, m2 = _moments(nxt, prob, rew, cont, int(horizon))
    start = np.asarray(start, dtype=np.float64)
    mean = float(start @ m1)
    var = max(float(start @ m2) - mean * mean, 0.0)
    return mean, float(np.sqrt(var))


@numba.njit(cache=True)
def _moments(nxt, prob, rew, cont, horizon):
    """E[G] and E[G^2] with h steps to go, h = 1..horizon, by backward recursion."""
    n, k_count = nxt.shape
    m1 = np.zeros(n)
    m2 = np.zeros(n)
    n1 = np.empty(n)
    n2 = np.empty(n)
    for _ in range(horizon):
        change = 0.0
        for s in range(n):
            a1 = 0.0
            a2 = 0.0
            for k in range(k_count):
                p = prob[s, k]
                if p == 0.0:
                    continue
                r = rew[s, k]
                c = cont[s, k]
                t = nxt[s, k]
                a1 += p * (r + c * m1[t])
                a2 += p * (r * r + c * (2.0 * r * m1[t] + m2[t]))
            d = abs(a1 - m1[s]) + abs(a2 - m2[s])
            if d > change:
                change = d
            n1[s] = a1
            n2[s] = a2
        m1[:] = n1
        m2[:] = n2
        if change < 1e-9:  # every start ends before the horizon: nothing moves any more
            break
    return m1, m2
