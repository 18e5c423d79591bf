"""The SEAPoT agent (Algorithm 1): follow the source policy, detect changes, explore only there.

The agent acts with pi^T (`seapot.composition`), which is the source policy until something is
learned. Every transition patches the target model (`seapot.target_model`) and goes to the
change monitor (`seapot.change`). When a change is seen at s, the sub-space around s is
extracted (`seapot.subspace`: the n-step closure, its frontier as local goals ordered by a
potential) and explored by a pluggable explorer (`seapot.explorers`) while the agent is in the
closure, until the region's stopping rule says it is solved (`seapot.region`). With
probability `active_epsilon` per step a sub-space is extracted although nothing changed
(active exploration, section 3.2), so that shortcuts opened by removed obstacles are found.

`SeapotConfig.paper()` is the algorithm as the paper describes it; the default differs where
the results in docs/results say it should, each difference a field of `SeapotConfig`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from seapot.change import SIGNALS, ChangeMonitor
from seapot.changepoint import DetectorSettings, settings_for_sensor
from seapot.composition import COMPOSITIONS, make_composition
from seapot.events import (
    ChangeDetected,
    EventBus,
    ExplorationStep,
    LocalPolicySolved,
    PolicyComposed,
    SubspaceExtracted,
)
from seapot.exceptions import ConfigError
from seapot.experience import Experience, TaskSlices
from seapot.explorers import EXPLORERS, ExplorerContext, make_explorer
from seapot.potentials import POTENTIALS, make_potential
from seapot.region import Region, Regions
from seapot.subspace import Reachability, Subspace, closure, extract_subspace, frontier
from seapot.target_model import TargetModel
from seapot.widening import Widening

_DETECTOR_KEYS = ("run_cap", "confirm", "window", "threshold", "rearm", "prune")
# Where the paper's SEAPoT differs from the default (`SeapotConfig.paper()`); the ablation in
# `seapot experiment ablation` switches these back one at a time.
PAPER = dict(composition="paper", optimism="bound", potential="source_value", signals=("bocpd",),
             active_epsilon=0.1, active_per="cycle", share_dynamics=False, m_new=1, target_model=False,
             regrow=True, widen=None, stop=None, resolve_loops=0)  # stop None: "first_goal" by the composition


@dataclass(frozen=True)
class SeapotConfig:
    """SEAPoT's parameters; the paper's values where it gives them.

    Attributes:
        n: closure size (the paper sets it empirically; 3 reaches round one obstacle in a
            (cell, heading) world).
        explorer: how a sub-space is explored: "rmax" (the paper's), "qlearning", "random",
            "epsilon_greedy".
        composition: "planning" (pi^T greedy in the target model) or "paper" (local policy in
            the sub-space, source policy elsewhere; see `seapot.composition`).
        optimism: what R-MAX assumes of a pair not yet tried in the target: "model" (what the
            target model predicts) or "bound" (an upper bound on returns in M': classic R-MAX).
            Active exploration always uses "bound": shortcuts are what the model cannot predict.
        potential: orders local goals: "target_value" (the target model's value),
            "source_value" or "manhattan".
        signals: change signals: "bocpd" (sensor changepoints, the paper's) and "model" (a
            transition the target model did not expect).
        active_epsilon: probability of active exploration (section 3.2), drawn per `active_per`.
        active_per: "step" (every step outside a sub-space) or "cycle" (once per cycle of
            Algorithm 1, line 3: at an episode's start and after each composed policy).
        target_model: whether the target model (`seapot.target_model`) informs the
            sub-spaces: M' grows from its predictions and R-MAX's ties go to its greedy
            action. False: M' is learned from what was seen in it alone (the paper's).
        regrow: the paper's remedy for a sub-space too small: when the composed policy comes
            back to a change it has already left, or meets one where its local policy has no
            action, the sub-space is extracted again with n one larger (up to `n_max`).
        n_max: the largest n regrowing and widening reach (n, if n is larger).
        widen: when the target model's value at a state falls more than this fraction of the
            source value's span below the source value there, the knowledge is not enough:
            pairs the source saw stay put are hoped open, ring by ring (`seapot.widening`);
            None: never. Needs the env's `successor_if_open`. It also makes active
            exploration one ring of hopes around the state, instead of an R-MAX sub-space.
        opened: where the sensor sees farther than before (something taken away): "hope"
            (one ring of hopes in the closure, with widening) or "explore" (a sub-space whose
            R-MAX values the pairs the source saw stay put at the bound).
        stop: when exploring a sub-space ends, asked as the agent leaves its closure:
            "first_goal" (Algorithm 1, line 11: at the first local goal reached, the paper's)
            or "settled" (when the explorer's own rule says nothing untried could still pay;
            an explorer that learns nothing is settled at once). None: "first_goal" under the
            paper's composition, else "settled".
        gamma: discount.
        m: R-MAX's known threshold (the paper's 1).
        m_new: the known threshold on new ground, states the source never acted in (a removed
            obstacle's cell, a hole that is gone), where no source prior backs one sample up;
            0: read off the source's noise (`seapot.target_model.auto_m_new`: 2 in voxelhome's
            80/20 houses, 8 on a slippery lake, 1 where moves are certain).
        explore_epsilon: random-action rate of the Q-learning and epsilon-greedy explorers.
        actions: A', the actions a sub-space may use; None: the env's `navigation_actions`
            (voxelhome: forward, turn left, turn right), or every action.
        share_dynamics: pool what is seen across task slices (`seapot.experience`).
        detector: overrides of the sensor detectors' `DetectorSettings` (run_cap, confirm,
            window, threshold, rearm, prune); the prior is scaled to the env's sensor.
        resolve_loops: a state the agent acts in this many times in one episode while
            following pi^T (and 2, 4, ... times as many) has the target model solved to within
            its tie first (`TargetModel.settle`): its swept values can be further from the
            fixed point than neighbours' values are apart far from the goal, and acting
            greedily on them then turns round in one cell until the step limit. 0: never.
    """

    n: int = 3
    explorer: str = "rmax"
    composition: str = "planning"
    optimism: str = "model"
    potential: str = "target_value"
    signals: tuple[str, ...] = ("bocpd", "model")
    active_epsilon: float = 0.0
    active_per: str = "step"
    target_model: bool = True
    regrow: bool = False
    n_max: int = 8
    widen: float | None = 0.75
    opened: str = "hope"
    stop: str | None = None
    gamma: float = 0.95
    m: int = 1
    m_new: int = 0
    explore_epsilon: float = 0.1
    actions: tuple[int, ...] | None = None
    share_dynamics: bool = True
    detector: dict | None = None
    resolve_loops: int = 8

    @classmethod
    def paper(cls, **overrides) -> SeapotConfig:
        """SEAPoT as the paper describes it (docs/paper.md maps each line to the code):
        Bayesian change detection only; R-MAX learning M' afresh from what was seen in it,
        with classic optimism, until a local goal is reached; goals ordered by the source
        value; the solution of the learned M' in the sub-space and the source policy
        elsewhere; a sub-space extracted again, n one larger, when that policy leads back
        to a change; active exploration drawn once per cycle with epsilon 0.1."""
        return cls(**{**PAPER, **overrides})

    @property
    def stops_at_first_goal(self) -> bool:
        """Whether exploring a sub-space ends at the first local goal (see `stop`)."""
        stop = self.stop if self.stop is not None else ("first_goal" if self.composition == "paper" else "settled")
        return stop == "first_goal"

    @property
    def largest_n(self) -> int:
        """The largest closure regrowing and widening reach: `n_max`, or n if that is larger."""
        return max(self.n_max, self.n)

    def __post_init__(self) -> None:
        def need(ok: bool, what: str) -> None:
            if not ok:
                raise ConfigError(f"SeapotConfig: {what}")

        need(isinstance(self.n, int) and self.n >= 1, f"n must be an int >= 1, got {self.n!r}")
        need(self.explorer in EXPLORERS, f"unknown explorer {self.explorer!r}; explorers: {', '.join(EXPLORERS)}")
        need(self.composition in COMPOSITIONS,
             f"unknown composition {self.composition!r}; compositions: {', '.join(COMPOSITIONS)}")
        need(self.optimism in ("model", "bound"), f"optimism must be 'model' or 'bound', got {self.optimism!r}")
        need(self.potential in POTENTIALS, f"unknown potential {self.potential!r}; potentials: {', '.join(POTENTIALS)}")
        signals = tuple(self.signals)
        unknown = sorted(set(signals) - set(SIGNALS))
        need(not unknown, f"unknown change signals {unknown}; signals: {', '.join(SIGNALS)}")
        object.__setattr__(self, "signals", signals)
        need(0.0 <= self.active_epsilon <= 1.0, f"active_epsilon must be in [0, 1], got {self.active_epsilon!r}")
        need(self.active_per in ("step", "cycle"), f"active_per must be 'step' or 'cycle', got {self.active_per!r}")
        need(isinstance(self.n_max, int) and self.n_max >= 1, f"n_max must be an int >= 1, got {self.n_max!r}")
        need(isinstance(self.resolve_loops, int) and self.resolve_loops >= 0,
             f"resolve_loops must be an int >= 0, got {self.resolve_loops!r}")
        need(self.stop in (None, "first_goal", "settled"),
             f"stop must be 'first_goal', 'settled' or None, got {self.stop!r}")
        need(self.opened in ("hope", "explore"), f"opened must be 'hope' or 'explore', got {self.opened!r}")
        need(self.widen is None or (isinstance(self.widen, (int, float)) and self.widen > 0),
             f"widen must be a positive fraction or None, got {self.widen!r}")
        if not self.target_model:
            need(self.composition != "planning" and self.potential != "target_value",
                 "target_model=False needs composition='paper' and a potential other than 'target_value' "
                 "(both read the target model)")
        need(0.0 < self.gamma < 1.0, f"gamma must be in (0, 1), got {self.gamma!r}")
        need(isinstance(self.m, int) and self.m >= 1, f"m must be an int >= 1, got {self.m!r}")
        need(isinstance(self.m_new, int) and self.m_new >= 0, f"m_new must be an int >= 0, got {self.m_new!r}")
        need(0.0 <= self.explore_epsilon <= 1.0, f"explore_epsilon must be in [0, 1], got {self.explore_epsilon!r}")
        if self.actions is not None:
            actions = tuple(self.actions)
            need(len(actions) > 0 and all(isinstance(a, int) and a >= 0 for a in actions),
                 f"actions must be non-empty action indices, got {self.actions!r}")
            object.__setattr__(self, "actions", actions)
        if self.detector is not None:
            need(isinstance(self.detector, dict), f"detector must be a table of settings, got {self.detector!r}")
            bad = sorted(set(self.detector) - set(_DETECTOR_KEYS))
            need(not bad, f"detector has no setting {bad}; settings: {', '.join(_DETECTOR_KEYS)}")
            try:
                DetectorSettings(**self.detector)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"SeapotConfig: detector: {exc}") from None


class SeapotAgent:
    """SEAPoT (Algorithm 1) on top of source knowledge.

    Args:
        source: the source task's `SourceKnowledge`.
        config: parameters.
        rng: all of the agent's randomness.
        bus: where decisions are reported.
        env: the target environment (its sensor, task slices, navigation actions, geometry).
    """

    name = "seapot"

    def __init__(self, source, config: SeapotConfig = SeapotConfig(), *,
                 rng: np.random.Generator, bus: EventBus | None = None, env=None) -> None:
        self.source, self.config, self.rng = source, config, rng
        self.bus = bus if bus is not None else EventBus()
        from seapot.envs.contract import contract

        terms = contract(env)  # what the env says of itself (seapot.envs.contract)
        S, A = source.n_states, source.n_actions
        k = terms.task_slices if config.share_dynamics else 1
        self.slices = TaskSlices(source, k)
        nav = config.actions or terms.navigation_actions
        self.actions = np.asarray(nav if nav is not None else range(A), dtype=np.int64)
        width = int(np.diff(source.reach_ptr).max(initial=1))
        self.model = TargetModel(source, Experience(self.slices, width), gamma=config.gamma, actions=self.actions,
                                 m_new=config.m_new)
        self.monitor = ChangeMonitor(source, self.slices, config.signals, _detector_settings(config, env))
        self.reach = Reachability.from_csr(source.reach_ptr, source.reach_next, S, A)
        self.source_policy = np.asarray(source.source_policy, dtype=np.int64)
        self.source_value = np.where(self.model.visited, np.asarray(source.value, dtype=np.float64), 0.0)
        # States where the source policy acts outside A' (a pick up) end a sub-space: local goals.
        self.exits = self.model.visited & ~np.isin(self.source_policy, self.actions)
        value = self.model.value if config.potential == "target_value" else self.source_value
        self.potential = make_potential(config.potential, value=value, env=env)
        self.composition = make_composition(config.composition, self.model, self.source_policy)
        self.regions = Regions()  # changed() after every phase change
        self.current: Region | None = None  # the region whose explorer chose the last action
        self.episode = self.t = 0
        self._mode = "source"
        self.exploration_steps = 0
        self.changes_detected = 0
        opens = terms.successor_if_open
        self.widening = None
        if config.widen is not None and config.target_model and opens is not None:
            self.widening = Widening(self.model, self.reach, self.source_value, self.actions, opens,
                                     loss=config.widen, n=config.n, n_max=config.largest_n)
        self._cycle = True  # a cycle of Algorithm 1 starts: active exploration may be drawn
        self._met: dict[int, int] = {}  # state -> times acted in this episode following pi^T
        self._left: set[int] = set()  # solved regions whose closure the agent left this episode

    # -- Agent protocol ---------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return self._mode

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        self.episode, self.t, self.current = episode, 0, None
        self._cycle = True
        self._left.clear()
        self._met = {}
        self.monitor.watch(state, features)
        self._check_short(int(state))

    def act(self, state: int) -> int:
        """Algorithm 1: explore in a sub-space being explored, else follow pi^T."""
        cfg = self.config
        region = self._exploring_at(state)
        if region is None and cfg.active_epsilon > 0 and (cfg.active_per == "step" or self._cycle):
            self._cycle = False
            if self.rng.random() < cfg.active_epsilon:  # line 3: "with probability epsilon explore target"
                self.bus.emit(ChangeDetected(self.episode, self.t, int(state), cfg.active_epsilon, "active"))
                if self.widening is None:
                    region = self._extract(int(state), "active")
                elif self.widening.centre is None:
                    self.widening.start(int(state), forced=True)
        if region is None and cfg.regrow and state in self.monitor.changed:
            region = self._regrow(int(state))
        self.current = region
        if region is not None:
            self._mode = "explore"
            return region.explorer.act(int(state), self.rng)
        if cfg.resolve_loops:
            self._resolve_loop(int(state))
        a = self.composition.act(int(state), self.regions, self.rng)
        self._mode = "source" if a == self.source_policy[state] else "local"
        return a

    def _resolve_loop(self, state: int) -> None:
        """Solve the target model exactly when pi^T keeps coming back to `state` (see
        `SeapotConfig.resolve_loops`): at the k-th, 2k-th, 4k-th, ... time this episode."""
        met = self._met[state] = self._met.get(state, 0) + 1
        k = self.config.resolve_loops
        if met % k == 0 and (met // k) & (met // k - 1) == 0:
            self.model.settle()

    def observe(self, state: int, action: int, reward: float, next_state: int,
                features: np.ndarray, done: bool) -> None:
        s, a, s2 = int(state), int(action), int(next_state)
        self.t += 1
        if self.config.regrow:
            held = self.regions.solved_holding(s)
            if held:
                self._left.update(r.id for r in held if s2 not in r.sub)
        verdict = self.model.observe(s, a, float(reward), s2, bool(done))
        if self.widening is not None:
            self.widening.observe(s, a, s2)
            if not done:  # a few array reads: the value may fall short without a new verdict
                self._check_short(s2)
        if self.current is not None:
            self._explore_step(self.current, s, a, float(reward), s2, bool(done))
        change = self.monitor.check(s, a, s2, bool(done), features, verdict)
        if change is None:
            return
        at = change.state
        self.changes_detected += 1
        if change.opened:  # what was patched as blocked near here may be open again
            near = closure(self.reach, at, self.config.n, self.actions)
            self.model.unpatch_blocked(near, self.actions)
        self.bus.emit(ChangeDetected(self.episode, self.t, at, change.probability, change.signal))
        if change.opened and self.widening is not None and self.config.opened == "hope":
            self.widening.start(at, forced=True, n=self.config.n)  # what the sensor now sees past
            return
        holder = self.regions.latest_holding(at)
        if holder is None:
            self._extract(at, change.signal, opened=change.opened)
            return
        holder.explorer.ctx.opened |= change.opened
        if holder.exploring:
            holder.explorer.refresh()
        else:
            holder.reopen()
            self.regions.changed(holder)

    # -- sub-spaces -------------------------------------------------------------------------
    def _exploring_at(self, state: int) -> Region | None:
        for r in reversed(self.regions_open):
            if state in r.sub:
                return r
        return None

    @property
    def regions_open(self) -> list[Region]:
        """The regions being explored (a handful at most, so acting looks up only these)."""
        return self.regions.open

    def _check_short(self, state: int) -> None:
        """Start widening where the model's value fell far short of the source's."""
        if self.widening is not None and self.widening.check(state):
            self.bus.emit(ChangeDetected(self.episode, self.t, state, float(self.config.widen), "short"))

    def _regrow(self, state: int) -> Region | None:
        """The paper's remedy (section 3.2): "the sub-space policy leads to a state that is still
        blocked, requiring multiple iterations of extracting and solving the sub-space".

        At a state where a change was seen, the latest solved sub-space holding it failed if
        the agent left its closure this episode and came back (the local policy handed it to a
        source policy that leads back into the change), or if this is where it was extracted
        and its local policy has no action here. Then it is extracted again here, n one larger
        (section 8: adaptive n); at `n_max`, the same sub-space is explored again.
        """
        holder = self.regions.latest_holding(state)
        if holder is None or holder.exploring:
            return None
        if holder.id not in self._left and not (state == holder.sub.state and state not in holder.policy):
            return None
        self._left.discard(holder.id)
        self.bus.emit(ChangeDetected(self.episode, self.t, state, 1.0, "again"))
        if holder.sub.n >= self.config.largest_n:
            holder.reopen()
            self.regions.changed(holder)
            return holder
        return self._extract(state, "again", n=holder.sub.n + 1)

    def _extract(self, state: int, trigger: str, opened: bool = False, n: int | None = None) -> Region:
        """Extract the sub-space MDP at `state` and start exploring it (Algorithm 1, lines 6-7)."""
        cfg = self.config
        n = cfg.n if n is None else n
        sub = extract_subspace(self.reach, state, n, self.actions, self.potential, len(self.regions),
                               exits=self.exits)
        if state not in sub:
            sub.add_state(state)
        # Sub-spaces being explored that overlap this one become part of it: two explorers
        # whose goals lie in each other's closures would hand the agent back and forth.
        merged = [r for r in self.regions if r.exploring and np.isin(r.sub.parent, sub.parent).any()]
        if merged:
            members = np.unique(np.concatenate([sub.closure] + [r.sub.closure for r in merged]))
            edge = frontier(self.reach, members, self.actions)
            phi = np.asarray(self.potential(edge), dtype=np.float64) if edge.size else np.zeros(0)
            order = np.argsort(-phi, kind="stable")
            sub = Subspace(sub.id, state, n, members, edge, edge[order], phi[order], sub.actions)
            for r in merged:
                r.retire()
        self.regions.changed(*merged)
        bound = max(float(sub.potentials.max(initial=-np.inf)), float(self.source_value[sub.closure].max()))
        ctx = ExplorerContext(
            self.model, self.source_policy, self.potential,
            optimism="bound" if trigger == "active" else cfg.optimism, bound=bound,
            learned_rows="model" if cfg.target_model else "empirical", opened=opened,
            near=closure(self.reach, state, 1, self.actions),
            gamma=cfg.gamma, m=cfg.m, epsilon=cfg.explore_epsilon)
        region = Region(sub, make_explorer(cfg.explorer, sub, ctx), trigger)
        self.regions.append(region)
        if self.bus.active:
            self.bus.emit(SubspaceExtracted(
                self.episode, self.t, sub.id, state, sub.n, tuple(sub.closure.tolist()),
                tuple(sub.frontier.tolist()), tuple(sub.local_goals.tolist()), tuple(sub.potentials.tolist())))
        return region

    def _explore_step(self, region: Region, s: int, a: int, r: float, s2: int, done: bool) -> None:
        region.explorer.observe(s, a, r, s2, done)
        region.steps += 1
        region.spell += 1
        self.exploration_steps += 1
        if self.bus.active:
            self.bus.emit(ExplorationStep(self.episode, self.t, region.id, s, a, s2))
        if (done or s2 not in region.sub) and region.settled(first_goal=self.config.stops_at_first_goal):
            self._solve(region, s2)

    def _solve(self, region: Region, goal: int) -> None:
        """Exploration is over: the local policy is solved and composed (Algorithm 1, line 8)."""
        policy = region.solve()
        self.regions.changed(region)
        self._cycle = True  # line 8 done: the next cycle of Algorithm 1 begins
        if self.bus.active:
            self.bus.emit(LocalPolicySolved(self.episode, self.t, region.id, int(goal), region.spell,
                                            tuple(sorted(policy.items()))))
            self.bus.emit(PolicyComposed(self.episode, self.t, region.id,
                                         tuple(self.composition.replaced(region))))

    # -- reporting --------------------------------------------------------------------------
    @property
    def changed(self) -> set[int]:
        """States where a change was seen."""
        return self.monitor.changed

    def change_probability(self, state: int) -> float:
        """The change probability from `state`'s latest sensor reading (0 if never read)."""
        return self.monitor.probability(state)

    def composed_policy(self) -> np.ndarray:
        """The target policy pi^T over all states."""
        return self.composition.policy(self.regions)


def _detector_settings(config: SeapotConfig, env) -> DetectorSettings | None:
    """Sensor detector settings scaled to the env's sensor (its contract's noise and range),
    with the config's overrides."""
    if "bocpd" not in config.signals:
        return None
    from seapot.envs.contract import contract

    settings = DetectorSettings()
    sensor = contract(env).sensor
    if sensor is not None and sensor.range is not None and sensor.noise > 0:
        settings = settings_for_sensor(sensor.noise, 0.0, sensor.range)
    return dataclasses.replace(settings, **(config.detector or {}))


@dataclass(frozen=True)
class PaperSeapotConfig(SeapotConfig):
    """The parameters of method `seapot-paper`: `SeapotConfig.paper()` as defaults."""

    composition: str = PAPER["composition"]
    optimism: str = PAPER["optimism"]
    potential: str = PAPER["potential"]
    signals: tuple[str, ...] = PAPER["signals"]
    active_epsilon: float = PAPER["active_epsilon"]
    active_per: str = PAPER["active_per"]
    share_dynamics: bool = PAPER["share_dynamics"]
    m_new: int = PAPER["m_new"]
    target_model: bool = PAPER["target_model"]
    regrow: bool = PAPER["regrow"]
    widen: float | None = PAPER["widen"]
    stop: str | None = PAPER["stop"]
    resolve_loops: int = PAPER["resolve_loops"]


@dataclass(frozen=True)
class NoSubspaceConfig(SeapotConfig):
    """The parameters of method `no_subspace`: the default with no change signal and no
    widening, so no sub-space is ever extracted; the target model and planning alone (the attribution arm:
    what selective exploration adds is the default's figure less this one's)."""

    signals: tuple[str, ...] = ()
    active_epsilon: float = 0.0
    widen: float | None = None


def build(env, source, rng, config: SeapotConfig, bus) -> SeapotAgent:
    return SeapotAgent(source, config, rng=rng, bus=bus, env=env)
