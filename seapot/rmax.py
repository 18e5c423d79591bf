"""R-MAX (Brafman and Tennenholtz): model-based exploration by optimism, with local replanning.

The agent plans in a fictitious model: a state-action pair visited fewer than `m` times leads
to a fictitious absorbing state paying `r_max` every step, so it is worth
V_max = r_max / (1 - gamma); once known, it uses the empirical model. Acting greedily in that
model explores exactly until the optimistic pairs it can reach are known. Learning the target
task this way from nothing is the paper's "no transfer" baseline, and R-MAX on a sub-space MDP
is how SEAPoT explores around a change (Algorithm 1, line 11).

Replanning never re-solves from scratch: a changed pair is a change in one state's Bellman
backup, so prioritised sweeping (`seapot.planning.PrioritizedSweeper`) starts there and walks
predecessors only as far as values move.

The agent works on any index space: for a sub-space MDP, map its states to 0..n-1, forbid
actions with `action_mask`, and make its local goals `terminal_states` with
`terminal_rewards`: entering a goal g ends the sub-task with reward r + terminal_reward(g)
(Lemma 3.7's r' = r + Phi(G)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numba
import numpy as np

from seapot import planning
from seapot.events import EventBus, StepTaken
from seapot.exceptions import ConfigError, SeapotError
from seapot.mdp import Solution
from seapot.model import TabularModel


REFRESH = ("every", "doubling")  # RMaxConfig.refresh


@dataclass(frozen=True)
class RMaxConfig:
    """R-MAX hyper-parameters.

    Attributes:
        gamma: discount of the planning model.
        m: visits after which a pair is known (the paper uses 1).
        r_max: reward per step of the fictitious state; at least the largest real reward
            (the paper's tasks pay +20 on completion).
        sweep_threshold: prioritised sweeping propagates a state's value change once it
            exceeds this; values stay within about gamma * threshold / (1 - gamma) of the fixed
            point of the current model.
        update_known: keep refining a known pair's empirical distribution with every visit (and
            replan locally). Classic R-MAX freezes it after m visits, which with m = 1 in a
            slippery world freezes a single sampled outcome as if it were certain.
        replan_budget: at most this many backups per observation (-1: until converged); the
            queue left over is worked off in later observations.
        refresh: when a known pair's refined distribution reaches the planning model (with
            `update_known`): "every" visit, or "doubling": at m, 2m, 4m, ... visits and whenever
            an outcome is met for the first time, as UCRL2 replans when a count doubles. Each
            refresh of a slippery house's pair sets off hundreds of backups however many visits
            came before; the estimate between doublings is from at least half the data.
    """

    gamma: float = 0.95
    m: int = 1
    r_max: float = 20.0
    sweep_threshold: float = 1e-3
    update_known: bool = True
    replan_budget: int = -1
    refresh: str = "doubling"

    def __post_init__(self) -> None:
        if not 0.0 < self.gamma < 1.0:
            raise ConfigError(f"R-MAX gamma must be in (0, 1), got {self.gamma}")
        if self.m < 1:
            raise ConfigError(f"R-MAX m (visits to know a pair) must be >= 1, got {self.m}")
        if self.refresh not in REFRESH:
            raise ConfigError(f"R-MAX refresh must be one of {', '.join(REFRESH)}, got {self.refresh!r}")

    @property
    def v_max(self) -> float:
        """The value of the fictitious state: r_max every step forever."""
        return self.r_max / (1.0 - self.gamma)


class RMaxAgent:
    """An R-MAX learner over states 0..n_states-1 and actions 0..n_actions-1.

    Args:
        n_states: number of states of the (sub-space) MDP.
        n_actions: number of actions.
        config: hyper-parameters.
        action_mask: bool (A,) or (S, A); False forbids an action (never chosen, never planned).
        terminal_states: states where the task ends on arrival (a sub-space's local goals);
            they are never backed up and never acted in.
        terminal_rewards: extra reward for arriving in each terminal state (default 0).
        model: an existing model to continue from (default: an empty one).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: RMaxConfig = RMaxConfig(),
        *,
        action_mask: np.ndarray | None = None,
        terminal_states: np.ndarray | None = None,
        terminal_rewards: np.ndarray | None = None,
        model: TabularModel | None = None,
    ) -> None:
        self.config = config
        self.n_states, self.n_actions = int(n_states), int(n_actions)
        self.model = model if model is not None else TabularModel(n_states, n_actions)
        if (self.model.n_states, self.model.n_actions) != (self.n_states, self.n_actions):
            raise ConfigError("the model's state and action counts differ from the agent's")
        self.allowed = self._allowed(action_mask)
        self.pinned = np.zeros(self.n_states, np.bool_)
        self.terminal_bonus = np.zeros(self.n_states)
        if terminal_states is not None:
            ts = np.asarray(terminal_states, dtype=np.int64)
            self.pinned[ts] = True
            if terminal_rewards is not None:
                self.terminal_bonus[ts] = np.asarray(terminal_rewards, dtype=np.float64)
        self.known = np.zeros((self.n_states, self.n_actions), np.bool_)
        rsa = np.where(self.allowed, config.v_max, -np.inf)
        cont = np.zeros(self.model.succ.shape)
        order = np.flatnonzero(~self.pinned).astype(np.int32)
        self.arrays = planning.PlanningArrays(self.model.succ, cont, rsa, order)
        self.value = np.where(self.pinned, 0.0, rsa.max(axis=1, initial=-np.inf))
        self.value[~np.isfinite(self.value)] = planning.NO_ACTION_VALUE
        self.sweeper = planning.PrioritizedSweeper(self.n_states, self.value,
                                                   config.sweep_threshold)
        self.last_backups = 0  # backups done by the latest observation's replanning
        if model is not None:
            self._absorb_model()

    # ---- acting -------------------------------------------------------------------------

    def q(self, s: int) -> np.ndarray:
        """Q(s, .) in the optimistic model (forbidden actions are -inf)."""
        a = self.arrays
        return planning.q_state(a.succ, a.cont, a.rsa, self.value, s, self.config.gamma)

    def act(self, s: int, rng: np.random.Generator) -> int:
        """The greedy action in the optimistic model; ties broken uniformly with `rng`."""
        a = self.arrays
        best, n_best = _best_actions(a.succ, a.cont, a.rsa, self.value, s, self.config.gamma)
        if n_best == 0:
            raise SeapotError(f"state {s} has no allowed action")
        if n_best == 1:
            return int(best[0])
        return int(best[rng.integers(n_best)])

    def greedy_policy(self) -> np.ndarray:
        """The greedy action of every state (lowest index on ties), shape (S,)."""
        return self.q_table().argmax(axis=1)

    def q_table(self) -> np.ndarray:
        """Q for every pair in the optimistic model, shape (S, A)."""
        return planning.q_values(self.arrays, self.value, self.config.gamma)

    # ---- learning -----------------------------------------------------------------------

    def observe(self, s: int, a: int, r: float, s2: int, terminated: bool) -> bool:
        """Learn from one transition and replan; returns True if (s, a) just became known.

        Pass `terminated` (the task ended), not a time-limit truncation: a truncated episode
        says nothing about the model.
        """
        k = self.model.update(s, a, r, s2, terminated)
        if self.model.capacity != self.arrays.cont.shape[2]:
            self._widen()
        visits = self.model.total[s, a]
        need = self.config.m
        newly_known = visits >= need and not self.known[s, a]
        refine = self.config.update_known and _refresh_due(
            visits, self.model.count[s, a, k] == 1, need, self.config.refresh == "doubling")
        if visits < need or not (newly_known or refine):
            self.last_backups = 0
            return False
        if newly_known:
            self.known[s, a] = True
        self._refresh(s, a)
        self.replan(s)
        return bool(newly_known)

    def replan(self, s: int) -> int:
        """Back up `s` (whose model changed) and whatever its change reaches; returns backups."""
        self.sweeper.push(s)
        self.last_backups = self.sweeper.run(self.arrays, self.value, self.pinned,
                                             self.model.predecessors, self.config.gamma,
                                             self.config.replan_budget)
        return self.last_backups

    def solve(self, tol: float = 1e-6) -> int:
        """A full warm-started Gauss-Seidel solve of the optimistic model; returns sweeps."""
        self.value, sweeps = planning.value_iteration(
            self.arrays, gamma=self.config.gamma, tol=tol, value0=self.value)
        self.sweeper.propagated[:] = self.value
        return sweeps

    def exploit_solution(self, tol: float = 1e-6) -> Solution:
        """Solve the learned model without optimism: only known, allowed pairs count.

        This is what the agent knows of the task (the source knowledge of SEAPoT): states with
        no known action are worth 0 and their policy entry is 0.
        """
        usable = self.known & self.allowed
        rsa = np.where(usable, self.arrays.rsa, -np.inf)
        cont = np.where(usable[:, :, None], self.arrays.cont, 0.0)
        order = planning.backward_order(self.arrays.succ, cont)
        arrays = planning.PlanningArrays(self.arrays.succ, cont, rsa, order[~self.pinned[order]])
        value, sweeps = planning.value_iteration(arrays, gamma=self.config.gamma, tol=tol)
        q = planning.q_values(arrays, value, self.config.gamma)
        policy = np.where(usable.any(axis=1), q.argmax(axis=1), 0)
        return Solution(value, q, policy, sweeps)

    @property
    def n_known(self) -> int:
        return int(self.known.sum())

    # ---- internals ----------------------------------------------------------------------

    def _allowed(self, action_mask: np.ndarray | None) -> np.ndarray:
        shape = (self.n_states, self.n_actions)
        if action_mask is None:
            return np.ones(shape, np.bool_)
        mask = np.asarray(action_mask, dtype=np.bool_)
        if mask.shape not in (shape, (self.n_actions,)):
            raise ConfigError(f"action_mask must have shape ({self.n_actions},) or {shape}, "
                              f"got {mask.shape}")
        return np.broadcast_to(mask, shape).copy()

    def _refresh(self, s: int, a: int) -> None:
        m = self.model
        _refresh_pair(m.succ, m.done, m.count, m.reward_sum, m.total, self.allowed,
                      self.pinned, self.terminal_bonus, self.arrays.cont, self.arrays.rsa, s, a)

    def _widen(self) -> None:
        k_new = self.model.capacity
        pad = ((0, 0), (0, 0), (0, k_new - self.arrays.cont.shape[2]))
        self.arrays.cont = np.pad(self.arrays.cont, pad)
        self.arrays.succ = self.model.succ

    def _absorb_model(self) -> None:
        """Take over pairs an existing model already knows, then solve once."""
        self.arrays.cont = np.zeros(self.model.succ.shape)
        self.arrays.succ = self.model.succ
        for s, a in np.argwhere(self.model.total >= self.config.m):
            self.known[s, a] = True
            self._refresh(int(s), int(a))
        self.solve()


@numba.njit(cache=True)
def _refresh_due(visits, first_outcome, m, doubling):
    """Whether a known pair's visit refreshes its planning model (see `RMaxConfig.refresh`)."""
    if not doubling or first_outcome:
        return True
    if visits % m != 0:
        return False
    t = visits // m
    return (t & (t - 1)) == 0


@numba.njit(cache=True)
def _refresh_pair(succ, done, count, reward_sum, total, allowed, pinned, bonus, cont, rsa, s, a):
    if not allowed[s, a]:
        return
    n = total[s, a]
    r = 0.0
    for k in range(succ.shape[2]):
        c = count[s, a, k]
        p = c / n
        r += reward_sum[s, a, k] / n
        s2 = succ[s, a, k]
        if c == 0 or done[s, a, k]:
            cont[s, a, k] = 0.0
        elif pinned[s2]:  # entering a terminal state: its reward, and nothing after
            cont[s, a, k] = 0.0
            r += p * bonus[s2]
        else:
            cont[s, a, k] = p
    rsa[s, a] = r


@numba.njit(cache=True)
def _best_actions(succ, cont, rsa, value, s, gamma):
    q = planning.q_state(succ, cont, rsa, value, s, gamma)
    best = np.empty(q.shape[0], np.int64)
    top = q.max()
    n = 0
    if top == -np.inf:
        return best, 0
    for a in range(q.shape[0]):
        if q[a] >= top - 1e-9:
            best[n] = a
            n += 1
    return best, n


# ---- running episodes --------------------------------------------------------------------


@dataclass(frozen=True)
class EpisodeResult:
    """What one episode did."""

    total_reward: float
    steps: int
    terminated: bool
    newly_known: int


StateHook = Callable[[int, np.ndarray], None]


def run_episode(
    env: Any,
    agent: RMaxAgent,
    adapter: Any,
    rng: np.random.Generator,
    *,
    max_steps: int | None = None,
    on_state: StateHook | None = None,
    bus: EventBus | None = None,
    episode: int = 0,
) -> EpisodeResult:
    """Run one learning episode of `agent` in `env` and return its totals.

    The env is reset with a seed drawn from `rng`, so one generator fixes the whole run.

    Args:
        env: a Gymnasium env with a discrete state (through `adapter`).
        agent: the learner; it acts and observes every step.
        adapter: a `seapot.adapter.StateAdapter` for `env`.
        rng: all randomness of the run (env seeds and tie-breaking).
        max_steps: stop after this many steps (the env's own time limit also applies).
        on_state: called with (state, sensor features) for every state visited, the start
            state included; source learning records sensor histories this way.
        bus: if given, a `StepTaken` event (mode "learn") per step.
        episode: the episode number for events.
    """
    obs, info = env.reset(seed=int(rng.integers(2**31 - 1)))
    s = adapter.state(obs, info)
    if on_state is not None:
        on_state(s, adapter.features(obs, info))
    total, steps, known, terminated = 0.0, 0, 0, False
    while max_steps is None or steps < max_steps:
        a = agent.act(s, rng)
        obs, r, terminated, truncated, info = env.step(a)
        s2 = adapter.state(obs, info)
        known += agent.observe(s, a, float(r), s2, bool(terminated))
        if on_state is not None:
            on_state(s2, adapter.features(obs, info))
        if bus is not None and bus.active:
            bus.emit(StepTaken(episode, steps, s, a, s2, float(r), mode="learn"))
        total += float(r)
        steps += 1
        s = s2
        if terminated or truncated:
            break
    return EpisodeResult(total, steps, bool(terminated), known)
