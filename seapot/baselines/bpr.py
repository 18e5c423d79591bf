"""Bayesian policy reuse (Rosman, Hawasly and Ramamoorthy 2016), with the BPR-EI selection.

BPR faces a task it assumes is one of a library of known tasks and, episode by episode,
picks which library policy to run. It keeps a belief beta(tau) over the library tasks
(uniform at first) and an observation model P(U | tau, pi), the distribution of the episode's
return U when policy pi runs in task tau (`seapot.baselines.library`, Gaussian with the
exact moments). Each episode it chooses by expected improvement, BPR-EI:

    U+  = max_pi sum_tau beta(tau) E[U | tau, pi]
    pi* = argmax_pi sum_tau beta(tau) P(U > U+ | tau, pi),

runs pi* for the whole episode, observes its return and updates the belief by Bayes' rule,
beta(tau) proportional to P(U | tau, pi*) beta(tau). BPR does not learn new policies: in a
task that is not in its library it can only settle on the library policy that seems best,
which is exactly what the SEAPoT paper reports (section 7).

Defaults: uniform prior, a Gaussian observation model whose standard deviation is floored at
`min_std` = 1 reward unit (a deterministic policy in a task where it always fails gets a
return of exactly -H, and a zero-width Gaussian would make every other return impossible),
and a belief floor of 1e-12 per task before normalising, so that one surprising episode
cannot remove a task forever (Rosman et al. leave numerical safeguards to the implementer).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from seapot.baselines.library import PolicyLibrary
from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class BPRConfig:
    """BPR-EI's parameters.

    Attributes:
        min_std: floor of the observation model's standard deviation (reward units).
        belief_floor: smallest belief a task keeps after an update (before normalising).
        library_size: source variants in a library built around the env when none is given
            (the source world plus library_size - 1 worlds with furniture moved).
    """

    min_std: float = 1.0
    belief_floor: float = 1e-12
    library_size: int = 4

    def __post_init__(self) -> None:
        if self.min_std <= 0 or not 0.0 <= self.belief_floor < 1.0 or self.library_size < 1:
            raise ConfigError(f"bpr: need min_std > 0, 0 <= belief_floor < 1, library_size >= 1; "
                              f"got {self.min_std}, {self.belief_floor}, {self.library_size}")


class BPRAgent:
    """BPR-EI over a `PolicyLibrary`.

    Args:
        library: the library tasks' policies and observation model.
        config: parameters.
        rng: breaks ties between equally good policies.
    """

    name = "bpr"
    mode = "source"

    def __init__(self, library: PolicyLibrary, config: BPRConfig, rng: np.random.Generator) -> None:
        self.library, self.config, self.rng = library, config, rng
        self.mean = library.mean
        self.std = np.maximum(library.std, config.min_std)
        self.belief = np.full(library.size, 1.0 / library.size)
        self.chosen = 0
        self.ret = 0.0
        self._started = False
        self.choices: list[int] = []

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        if self._started:
            self.update(self.chosen, self.ret)
        self._started = True
        self.chosen = self.select()
        self.choices.append(self.chosen)
        self.ret = 0.0

    def act(self, state: int) -> int:
        return int(self.library.policies[self.chosen, state])

    def observe(self, state, action, reward, next_state, features, done) -> None:
        self.ret += reward

    def select(self) -> int:
        """BPR-EI: the policy most likely to beat the best expected return under the belief."""
        expected = self.belief @ self.mean  # (policies,)
        u_plus = expected.max()
        improve = self.belief @ (1.0 - ndtr((u_plus - self.mean) / self.std))
        best = np.flatnonzero(improve >= improve.max() - 1e-12)
        return int(best[0]) if best.size == 1 else int(best[self.rng.integers(best.size)])

    def update(self, policy: int, ret: float) -> None:
        """Bayes' rule with the Gaussian observation model of `policy`'s return `ret`."""
        mu, sd = self.mean[:, policy], self.std[:, policy]
        log_lik = -0.5 * ((ret - mu) / sd) ** 2 - np.log(sd)
        log_post = np.log(self.belief) + log_lik
        post = np.exp(log_post - log_post.max())
        post = np.maximum(post / post.sum(), self.config.belief_floor)
        self.belief = post / post.sum()

    def greedy_policy(self) -> np.ndarray:
        """The policy BPR would run next."""
        return self.library.policies[self.select()].copy()


def build(env, source, rng, config: BPRConfig, bus) -> BPRAgent:
    """BPR over `source` if it is a `PolicyLibrary`; otherwise over a library built around
    the env's current world (it plus `library_size - 1` worlds with one busy cell blocked)."""
    from seapot.baselines.library import PolicyLibrary, library_around

    library = source if isinstance(source, PolicyLibrary) else library_around(env, config.library_size)
    return BPRAgent(library, config, rng)
