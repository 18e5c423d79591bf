"""Policy transfer using reward shaping (Brys, Harutyunyan, Taylor and Nowe 2015).

The source policy becomes advice: a reward R_adv(s, a) = scale if a is the source policy's
action in s, else 0. Advice of that shape is not potential-based, so it could change what is
optimal; the paper turns it into a dynamic potential-based shaping (Harutyunyan et al.
2015): a potential Phi(s, a) is learned on-line, by SARSA, as the value of -R_adv
(Phi(s, a) += beta (-R_adv(s, a) + gamma Phi(s', a') - Phi(s, a))), and the learner gets the
shaping reward F = gamma Phi_{t+1}(s', a') - Phi_t(s, a) on top of the task's reward. In
expectation F equals R_adv, so the learner is pulled towards the source policy early, while
the potential-based form keeps the target task's optimal policy optimal: following the
source into a new obstacle earns nothing in the long run, so the agent learns its way round.

The learner is SARSA(lambda), as Brys et al. learn (the shaping term needs the next action
a', which SARSA has), with replacing traces (Singh and Sutton 1996: a revisited pair's trace
is reset to 1, not added to; the worlds here slip, so pairs recur within an episode, and
accumulating traces would over-credit those loops). The traces are sparse: only pairs whose
trace is at least `trace_min` are kept and updated, about log(trace_min) / log(gamma lambda)
of them (44 at lambda = 0.9), so a step costs the same on the household as on the
Minecraft-like house. lambda = 0 is one-step SARSA, exactly the learner without traces. The
potential Phi is learnt by one-step SARSA, as in Harutyunyan et al.

Defaults: alpha = 0.1, beta = 0.1 (the potential's step size, as fast as the learner),
gamma = 0.95, epsilon = 0.1, scale = 1 (one unit of advice per step against the -1 step cost),
Phi starting at 0 and Q at r_step / (1 - gamma) (`seapot.baselines.common.initial_value`, -20
here; 0 would be optimistic under -1 a step and make the learner try every invalid action).
Only the task's actions are taken. The paper's tile coding for continuous states has no
counterpart in these tabular tasks.

lambda defaults to 0 (one-step SARSA), measured rather than taken from the literature (the
value Brys et al. used could not be checked here; 0.9 is the common choice). On the household
pick-and-place task with a sofa, traces cost RS dearly: average reward -1,154 at lambda = 0,
-1,891 at 0.2, -2,054 at 0.5, -2,423 at 0.9 (10 runs of 100 episodes,
docs/results/baselines.md). There pick up and put down are task actions but invalid in most
states; a trace hands each -10 back to the pairs that led there, pushing them below Q0, so
untried pairs (invalid ones included) become the greedy choice: the traces turn the
pessimistic start into an optimistic one. In navigation, where every task action is valid,
traces help: the same house and sofa, navigating, averages -105.6 at lambda = 0.9 against
-165.4 at 0 (96% against 91% success). Set `lam` to learn with traces.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from seapot.adapter import n_actions
from seapot.envs.contract import n_states
from seapot.baselines.common import initial_value, task_actions
from seapot.baselines.qtable import QTable
from seapot.exceptions import ConfigError


@dataclass(frozen=True)
class RewardShapingConfig:
    """Parameters of the shaped SARSA learner.

    Attributes:
        alpha: step size of the learner's Q.
        beta: step size of the potential Phi.
        gamma: discount (of both).
        epsilon: exploration rate of the epsilon-greedy behaviour.
        scale: advice reward for taking the source policy's action.
        q0: initial Q value; None: r_step / (1 - gamma) (`common.initial_value`).
        lam: lambda, the decay of the eligibility traces (0: one-step SARSA).
        trace_min: traces below this are dropped.
    """

    alpha: float = 0.1
    beta: float = 0.1
    gamma: float = 0.95
    epsilon: float = 0.1
    scale: float = 1.0
    q0: float | None = None
    lam: float = 0.0
    trace_min: float = 1e-3

    def __post_init__(self) -> None:
        if not (0.0 < self.alpha <= 1.0 and 0.0 < self.beta <= 1.0):
            raise ConfigError(f"reward shaping: alpha and beta must be in (0, 1], got {self.alpha}, {self.beta}")
        if not 0.0 <= self.gamma < 1.0 or not 0.0 <= self.epsilon <= 1.0:
            raise ConfigError(f"reward shaping: need 0 <= gamma < 1 and 0 <= epsilon <= 1, "
                              f"got {self.gamma}, {self.epsilon}")
        if not 0.0 <= self.lam <= 1.0 or not 0.0 < self.trace_min < 1.0:
            raise ConfigError(f"reward shaping: need 0 <= lam <= 1 and 0 < trace_min < 1, "
                              f"got {self.lam}, {self.trace_min}")


class RewardShapingAgent:
    """SARSA with the source policy as dynamic potential-based advice.

    Args:
        n_states, n_actions: the target task's sizes.
        source_policy: (S,) the source task's policy.
        config: parameters, with `q0` given (`build` applies the rule).
        rng: all of the agent's randomness.
        actions: the task's actions (default: all).
    """

    name = "rs"
    mode = "learn"
    compiled_learning = True  # its episodes may be stepped in compiled code (seapot.run.compiled)

    def __init__(self, n_states: int, n_actions: int, source_policy: np.ndarray,
                 config: RewardShapingConfig, rng: np.random.Generator,
                 actions: np.ndarray | None = None) -> None:
        if config.q0 is None:
            raise ConfigError("reward shaping: the agent needs q0; build() derives it from the task")
        self.config, self.rng = config, rng
        self.source_policy = np.asarray(source_policy, dtype=np.int64)
        self.table = QTable(n_states, n_actions, config.alpha, config.gamma, config.q0, actions)
        self.phi = np.zeros((int(n_states), int(n_actions)))
        self.pending: tuple[int, int, float, int] | None = None  # (s, a, r, s') awaiting a'
        self.trace_pairs = np.zeros(0, np.int64)  # flat indices s * A + a with a live trace
        self.traces = np.zeros(0)

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        self.pending = None  # the last step of a truncated episode has no a': no update
        self.trace_pairs, self.traces = self.trace_pairs[:0], self.traces[:0]

    def act(self, state: int) -> int:
        a = self.table.epsilon_greedy(state, self.config.epsilon, self.rng)
        if self.pending is not None:
            self._learn(*self.pending, a)
            self.pending = None
        return a

    def observe(self, state, action, reward, next_state, features, done) -> None:
        if done:
            self._learn(state, action, reward, next_state, None)
        else:
            self.pending = (int(state), int(action), float(reward), int(next_state))

    def advice(self, s: int, a: int) -> float:
        """R_adv(s, a): the source policy's vote for taking a in s."""
        return self.config.scale if self.source_policy[s] == a else 0.0

    def greedy_policy(self) -> np.ndarray:
        return self.table.policy()

    def _learn(self, s: int, a: int, r: float, s2: int, a2: int | None) -> None:
        """One SARSA step of the potential, then a SARSA(lambda) step of the learner with F
        added to r."""
        c = self.config
        phi_sa = self.phi[s, a]
        phi_next = 0.0 if a2 is None else self.phi[s2, a2]
        self.phi[s, a] = phi_sa + c.beta * (-self.advice(s, a) + c.gamma * phi_next - phi_sa)
        if a2 is not None and (s2, a2) == (s, a):
            phi_next = self.phi[s, a]  # Phi_{t+1}(s', a') when it is the pair just updated
        shaping = c.gamma * phi_next - phi_sa
        q = self.table.q
        target = r + shaping + (0.0 if a2 is None else c.gamma * q[s2, a2])
        self._credit(s * q.shape[1] + a, target - q[s, a], done=a2 is None)

    def _credit(self, pair: int, delta: float, done: bool) -> None:
        """Q += alpha delta e over the live traces, with e(pair) replaced by 1; then decay."""
        c = self.config
        if c.lam == 0.0:  # one-step SARSA: no trace outlives its step
            self.table.q.reshape(-1)[pair] += c.alpha * delta
            return
        pairs, traces = self.trace_pairs, self.traces
        hit = np.flatnonzero(pairs == pair)
        if hit.size:
            traces[hit[0]] = 1.0
        else:
            pairs, traces = np.append(pairs, pair), np.append(traces, 1.0)
        q = self.table.q.reshape(-1)
        q[pairs] += (c.alpha * delta) * traces
        if done:
            pairs, traces = pairs[:0], traces[:0]
        else:
            traces *= c.gamma * c.lam
            live = traces >= c.trace_min
            if not live.all():
                pairs, traces = pairs[live], traces[live]
        self.trace_pairs, self.traces = pairs, traces


def build(env, source, rng, config: RewardShapingConfig, bus) -> RewardShapingAgent:
    """Shaped SARSA(lambda) on the env's task actions, Q0 by its rule unless given."""
    q0 = config.q0 if config.q0 is not None else initial_value(env, config.gamma)
    return RewardShapingAgent(n_states(env), n_actions(env), source.source_policy,
                              dataclasses.replace(config, q0=q0), rng, task_actions(env))
