"""Probabilistic policy reuse (Fernandez and Veloso 2006): PRQ-learning with pi-reuse.

A Q-learner for the target task that reuses past policies as a probabilistic bias. Each
episode it picks one policy of {the past policies, its own new policy} by a softmax over their
average reuse gains W (temperature tau, raised by delta_tau every episode). With its own
policy it runs an epsilon-greedy Q-learning episode; with a past policy it runs pi-reuse: at
step h of the episode it follows the past policy with probability psi_h and acts
epsilon-greedily on its own Q otherwise, psi_1 = psi and psi_{h+1} = psi_h * upsilon. Q is
updated on every step either way, and the episode's discounted return updates the chosen
policy's W. The library here is the source policy (the paper's single-source setting), so
the choice is between reusing it and learning alone.

Defaults follow the paper's grid-world experiments (psi = 1, tau starts at 0 and grows by
0.05 per episode, gamma = 0.95, alpha = 0.05) with three documented changes:

- epsilon: the paper's epsilon-greedy is an exploitation probability that starts at 0 and
  grows by 0.0005 per episode, tuned for thousands of episodes; over the 100 episodes of these
  experiments it would stay near-random, so here epsilon is a constant exploration rate, 10%
  by default (the rate the SEAPoT paper uses for epsilon-greedy exploration).
- upsilon: the paper's 0.95 suits its short episodes (psi is 1/e after 20 steps); an
  optimal household episode takes about 50, and at 0.95 the past policy has mostly stopped
  guiding long before the goal. Reuse helps an episode when the past policy carries the
  agent all the way, so the rule here asks for exactly that, half the time: the decays over
  the source's expected episode multiply to 1/2, upsilon^(H (H - 1) / 2) = 1/2, i.e.
  upsilon = 2^(-2 / (H (H - 1))). H is the source policy's expected episode length, computed
  exactly in the source model (`SourceKnowledge.as_mdp`) from the task's start distribution
  (sampled from resets of a copy of the env; for a non-voxelhome env, uniform over the states
  the source acted in), capped at the env's step limit: H = 50.5 and upsilon = 0.9994 on the
  household (Minecraft-like house: H = 113, 0.99989; the taxi grid's navigation: H = 10.3,
  0.986). A first rule, psi falling to 1/e at H (upsilon = exp(-1 / H) = 0.980), did much
  worse on household/sofa (docs/results/baselines.md). `upsilon` set explicitly overrides it.
- Q0: r_step / (1 - gamma) (`seapot.baselines.common.initial_value`, -20 here) instead of 0,
  which under -1 a step is optimistic and makes the learner try every invalid action.

Only the task's actions (`seapot.baselines.common.task_actions`) are ever taken; where the
past policy's action is not one of them, the step acts on the learner's own Q.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from seapot.adapter import n_actions
from seapot.baselines.common import initial_value, task_actions
from seapot.baselines.qtable import QTable
from seapot.envs.contract import contract, n_states
from seapot.exceptions import ConfigError
from seapot.mdp import TabularMDP


@dataclass(frozen=True)
class PPRConfig:
    """PRQ-learning's parameters.

    Attributes:
        psi: probability of following the past policy at the first step of a reuse episode.
        upsilon: decay of psi per step within an episode; None: 2^(-2 / (H (H - 1))), H the
            source policy's expected episode length (see the module docstring).
        alpha: Q-learning step size.
        gamma: discount (of Q-learning and of the reuse gain W).
        epsilon: exploration rate of the epsilon-greedy choices on the new policy.
        tau0: initial softmax temperature of the policy choice.
        delta_tau: temperature increase per episode.
        selection: "prq" (softmax over reuse gains, the PRQ-learning algorithm) or "reuse"
            (every episode is a pi-reuse episode of the source policy, the pi-reuse
            strategy on its own).
        q0: initial Q value; None: r_step / (1 - gamma) (`common.initial_value`).
    """

    psi: float = 1.0
    upsilon: float | None = None
    alpha: float = 0.05
    gamma: float = 0.95
    epsilon: float = 0.1
    tau0: float = 0.0
    delta_tau: float = 0.05
    selection: str = "prq"
    q0: float | None = None

    def __post_init__(self) -> None:
        for name in ("psi", "upsilon", "epsilon"):
            if getattr(self, name) is not None and not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"ppr: {name} must be in [0, 1], got {getattr(self, name)}")
        if not 0.0 < self.alpha <= 1.0 or not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"ppr: need 0 < alpha <= 1 and 0 <= gamma < 1, got {self.alpha}, {self.gamma}")
        if self.selection not in ("prq", "reuse"):
            raise ConfigError(f"ppr: selection must be 'prq' or 'reuse', got {self.selection!r}")


class PPRAgent:
    """PRQ-learning over a library of past policies plus the new one (the last index).

    Args:
        n_states, n_actions: the target task's sizes.
        library: (L, S) past policies (here: the source policy).
        config: parameters, with `upsilon` and `q0` given (`build` applies the rules).
        rng: all of the agent's randomness.
        actions: the task's actions (default: all).
    """

    name = "ppr"

    def __init__(self, n_states: int, n_actions: int, library: np.ndarray, config: PPRConfig,
                 rng: np.random.Generator, actions: np.ndarray | None = None) -> None:
        if config.upsilon is None or config.q0 is None:
            raise ConfigError("ppr: the agent needs upsilon and q0; build() derives them from the task")
        self.config, self.rng = config, rng
        self.library = np.atleast_2d(np.asarray(library, dtype=np.int64))
        self.table = QTable(n_states, n_actions, config.alpha, config.gamma, config.q0, actions)
        self.reusable = self.table.allowed[self.library]  # (L, S): the past action is a task action
        n = self.library.shape[0] + 1  # the past policies, then the new one
        self.gain = np.zeros(n)  # W: average discounted return of episodes that used each
        self.uses = np.zeros(n, np.int64)
        self.tau = config.tau0
        self.chosen = -1
        self.psi = config.psi
        self.h = 0
        self.ret = 0.0
        self._mode = "learn"
        self._started = False

    @property
    def mode(self) -> str:
        return self._mode

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        if self._started:
            self._close_episode()
        self._started = True
        self.chosen = self._choose()
        self.psi, self.h, self.ret = self.config.psi, 0, 0.0

    def act(self, state: int) -> int:
        if (self.chosen < self.library.shape[0] and self.rng.random() < self.psi
                and self.reusable[self.chosen, state]):
            self._mode = "source"
            return int(self.library[self.chosen, state])
        self._mode = "learn"
        return self.table.epsilon_greedy(state, self.config.epsilon, self.rng)

    def observe(self, state, action, reward, next_state, features, done) -> None:
        self.table.update(state, action, reward, next_state, done)
        self.ret += self.config.gamma ** self.h * reward
        self.h += 1
        self.psi *= self.config.upsilon

    def greedy_policy(self) -> np.ndarray:
        """What the agent has learned: the greedy policy of its Q-table."""
        return self.table.policy()

    def _choose(self) -> int:
        """The policy for this episode: softmax of tau * W (PRQ), or always the source."""
        if self.config.selection == "reuse":
            return 0
        z = self.tau * self.gain
        p = np.exp(z - z.max())
        p /= p.sum()
        return int(self.rng.choice(p.size, p=p))

    def _close_episode(self) -> None:
        k = self.chosen
        self.gain[k] = (self.gain[k] * self.uses[k] + self.ret) / (self.uses[k] + 1)
        self.uses[k] += 1
        self.tau += self.config.delta_tau


def expected_episode_length(mdp: TabularMDP, policy: np.ndarray, start: np.ndarray, cap: int) -> float:
    """E[steps until the episode ends] of `policy` in `mdp` from `start`, at most `cap` steps.

    L_{h+1}(s) = 1 + sum_s' T(s, pi(s), s') L_h(s') over transitions that do not end the
    episode, from L_0 = 0, until it stops changing or h = cap (a state the policy never leaves
    counts `cap`).
    """
    s_idx = np.arange(mdp.n_states)
    pol = np.asarray(policy, dtype=np.int64)
    nxt, cont = mdp.next_state[s_idx, pol], mdp.continuation()[s_idx, pol]
    length = np.zeros(mdp.n_states)
    for _ in range(int(cap)):
        new = 1.0 + (cont * length[nxt]).sum(axis=1)
        done = np.abs(new - length).max() < 1e-9
        length = new
        if done:
            break
    return float(np.asarray(start, dtype=np.float64) @ length)


def horizon_upsilon(env, source, samples: int = 1024) -> tuple[float, float]:
    """(upsilon, H): upsilon^(H (H - 1) / 2) = 1/2, H the source policy's expected episode length."""
    from seapot.baselines.library import variant_env
    from seapot.policy_evaluation import start_distribution

    try:
        start = start_distribution(variant_env(env, []), samples)
    except ConfigError:  # not a voxelhome env: the states the source acted in, uniformly
        acted = source.tried().any(axis=1)
        start = acted / max(acted.sum(), 1)
    cap = contract(env).max_steps or 10_000
    h = max(expected_episode_length(source.as_mdp(), source.source_policy, start, cap), 2.0)
    return float(2.0 ** (-2.0 / (h * (h - 1.0)))), h


def build(env, source, rng, config: PPRConfig, bus) -> PPRAgent:
    """PRQ-learning on the env's task actions, with upsilon and Q0 from their rules unless given."""
    upsilon = config.upsilon if config.upsilon is not None else horizon_upsilon(env, source)[0]
    q0 = config.q0 if config.q0 is not None else initial_value(env, config.gamma)
    config = dataclasses.replace(config, upsilon=upsilon, q0=q0)
    return PPRAgent(n_states(env), n_actions(env), source.source_policy[None, :], config, rng,
                    task_actions(env))
