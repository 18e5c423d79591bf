"""How different two tasks are (paper section 5), and the regret estimate of Theorem 3.11.

Task difference: for every state-action pair the two tasks share, the Jensen-Shannon distance
between their transition distributions, passed through a step function (1 above a threshold,
0.5 by default) and summed: Delta_{S,T} = sum_(s,a) I(JSD(T_S(s, a, .), T_T(s, a, .))). It counts
the places where source knowledge no longer applies. Distances are in base 2, so they lie in
[0, 1] and disjoint outcomes score exactly 1 (the paper does not fix the base; with base e the
same threshold would mean something slightly different).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import jensenshannon

from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class TaskDifference:
    """Delta and the per-pair distances behind it."""

    delta: int
    jsd: np.ndarray  # (S, A) distances; NaN where a pair is not shared
    threshold: float

    @property
    def changed_pairs(self) -> np.ndarray:
        """(k, 2) array of the (state, action) pairs that count towards delta."""
        return np.argwhere(np.nan_to_num(self.jsd, nan=0.0) > self.threshold)


def pairwise_jsd(next_a: np.ndarray, prob_a: np.ndarray, next_b: np.ndarray, prob_b: np.ndarray) -> np.ndarray:
    """JSD (base 2) between two padded (S, A, K) successor distributions, per pair.

    Pairs without a distribution in either task (all probabilities 0) get NaN: not shared.
    """
    if next_a.shape[:2] != next_b.shape[:2]:
        raise ConfigError(f"tasks do not share a state-action space: {next_a.shape[:2]} vs {next_b.shape[:2]}")
    S, A = next_a.shape[:2]
    na, nb = next_a.reshape(S * A, -1), next_b.reshape(S * A, -1)
    pa, pb = prob_a.reshape(S * A, -1), prob_b.reshape(S * A, -1)
    cand = np.concatenate([np.where(pa > 0, na, -1), np.where(pb > 0, nb, -2)], axis=1)  # the union
    dup = (cand[:, :, None] == cand[:, None, :]) & np.tri(cand.shape[1], k=-1, dtype=bool).T[None]
    first = ~dup.any(axis=1) & (cand >= 0)
    p = np.where(first, (pa[:, None, :] * (na[:, None, :] == cand[:, :, None])).sum(axis=2), 0.0)
    q = np.where(first, (pb[:, None, :] * (nb[:, None, :] == cand[:, :, None])).sum(axis=2), 0.0)
    shared = (pa.sum(axis=1) > 0) & (pb.sum(axis=1) > 0)
    out = np.full(S * A, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        out[shared] = jensenshannon(p[shared], q[shared], axis=1, base=2)
    out[shared] = np.nan_to_num(out[shared], nan=0.0)  # both empty after masking: identical
    return out.reshape(S, A)


def task_difference(source, target, threshold: float = 0.5) -> TaskDifference:
    """Delta_{S,T} between two models with `next_state` and `prob` (S, A, K) arrays.

    Args:
        source, target: e.g. a `TabularMDP`, voxelhome's `transition_table()`, or a learned
            model's `empirical_mdp()` (the paper estimates the target from a few episodes).
        threshold: the step function's threshold on the JSD.
    """
    if not 0.0 <= threshold <= 1.0:
        raise ConfigError(f"the JSD threshold must be in [0, 1] (base-2 distances), got {threshold}")
    jsd = pairwise_jsd(source.next_state, source.prob, target.next_state, target.prob)
    delta = int((np.nan_to_num(jsd, nan=0.0) > threshold).sum())
    return TaskDifference(delta, jsd, threshold)



def estimate_task_difference(source, env, episodes: int, rng: np.random.Generator,
                             threshold: float = 0.5) -> TaskDifference:
    """Delta as the paper's section 5 gets it: from a few target episodes, not exact tables.

    "We run a few episodes of the target task to obtain an initial estimate of the transition
    probabilities": `episodes` episodes of R-MAX learning in `env` (from nothing, so they try
    what they meet), whose empirical model is compared with the source's
    (`source.as_mdp()`, e.g. a `SourceKnowledge` learned by R-MAX) on the pairs both tried.
    A pair seen a few times in a slippery world can look changed by chance (a single slip
    outcome is far from an 80/20 distribution), so this estimate is biased upwards where the
    target is sampled thinly; the claims report it beside the exact Delta.
    """
    from seapot.envs.contract import make_adapter
    from seapot.rmax import RMaxAgent, run_episode

    if episodes < 1:
        raise ConfigError(f"estimating Delta needs at least one target episode, got {episodes}")
    adapter = make_adapter(env)
    agent = RMaxAgent(adapter.n_states, adapter.n_actions)
    for i in range(episodes):
        run_episode(env, agent, adapter, rng, episode=i)
    return task_difference(source.as_mdp(), agent.model.empirical_mdp(), threshold)

def diameter(subspace_size: np.ndarray | float, n_actions: int) -> np.ndarray:
    """The paper's diameter D = log_|A'| |S'| - 3, floored at 0 (the formula goes negative for
    sub-spaces smaller than |A'|^3 states, where no step is needed beyond the first)."""
    if n_actions < 2:
        raise ConfigError("the diameter formula needs at least two actions")
    size = np.asarray(subspace_size, dtype=np.float64)
    return np.maximum(np.log(np.maximum(size, 1.0)) / np.log(n_actions) - 3.0, 0.0)


def regret_estimate(subspace_size: np.ndarray | float, n_actions: int, mu_star: float,
                    exploration_reward: float = -1.0) -> np.ndarray:
    """Theorem 3.11's regret of one sub-space: D * mu* - sum of the D rewards while exploring.

    With a constant exploration reward r per step this is D * (mu* - r). Pass the closure
    size |C^n(s)| for each n to see the regret as a function of n.
    """
    d = diameter(subspace_size, n_actions)
    return d * (mu_star - exploration_reward)
