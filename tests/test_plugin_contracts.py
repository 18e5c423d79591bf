"""The contracts of the agent's plug-in points (issue 22): explorer, composition, potential and
change signal. Each `check_*` runs against every registered implementation, and against a
deliberately broken plug-in defined here, which it must reject. The contracts are stated in the
docstrings of seapot/explorers.py, composition.py, potentials.py and change.py."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from seapot.change import ChangeMonitor
from seapot.changepoint import BOCPD, DetectorBank, DetectorSettings
from seapot.composition import COMPOSITIONS, PaperComposition, PlanningComposition, make_composition
from seapot.driver import Driver
from seapot.explorers import EXPLORERS, Explorer, QLearningExplorer, make_explorer
from seapot.potentials import POTENTIALS, make_potential
from seapot.source import SourceKnowledge
from seapot.subspace import extract_subspace
from seapot.target_model import Verdict
from seapot.transfer import SeapotAgent, SeapotConfig
from voxelhome import House, VoxelHomeEnv

ROOM = House(name="room", plan=["......", "......", "......", ".....g"], landmarks={"g": "goal"})
BLOCKED = [(3, 1), (3, 2)]


def _env(blocked=()):
    env = VoxelHomeEnv(house=ROOM, task={"kind": "navigate", "goal": "goal"}, slip=0.2, sensor_noise=0.1)
    for x, y in blocked:
        env.world.place(x, y, "obstacle")
    return env


@pytest.fixture(scope="module")
def world():
    source = SourceKnowledge.from_model(_env(), np.random.default_rng(0))
    target = _env(BLOCKED)
    src_t, tgt_t = _env().transition_table(), target.transition_table()
    pi = np.asarray(source.source_policy)
    S = np.arange(source.n_states)
    # Where the source policy now runs into the obstacle: the change the tests explore around.
    hit = np.flatnonzero((src_t.next_state[S, pi, 0] != tgt_t.next_state[S, pi, 0])
                         & (tgt_t.next_state[S, pi, 0] == S))
    assert hit.size, "the obstacle should block the source policy somewhere"
    return SimpleNamespace(source=source, target=target, table=tgt_t, centre=int(hit[0]))


def _agent(world, **config):
    return SeapotAgent(world.source, SeapotConfig(**config), rng=np.random.default_rng(0), env=world.target)


def _step(world, s, a, rng):
    t = world.table
    k = rng.choice(t.prob.shape[2], p=t.prob[s, a])
    return int(t.next_state[s, a, k]), float(t.reward[s, a, k]), bool(t.done[s, a, k])


# -- explorer -------------------------------------------------------------------------------

def _valid_action(a, actions) -> bool:
    return isinstance(a, int) and not isinstance(a, bool) and a in set(actions.tolist())


def _meet_the_change(world, agent):
    """The agent runs into the obstacle at the centre and extracts the sub-space there."""
    c, a = world.centre, int(world.source.source_policy[world.centre])
    s2, r, done = _step(world, c, a, np.random.default_rng(1))
    agent.model.observe(c, a, r, s2, done)
    return agent._extract(c, "model")


def _spell(world, agent, explorer, sub, rng, steps=200):
    """One visit to the closure from the centre, the explorer acting, until a local goal."""
    actions = np.asarray(sub.actions)
    s = world.centre
    for _ in range(steps):
        a = explorer.act(s, rng)
        assert _valid_action(a, actions), f"act({s}) gave {a!r}, not an int of A' {actions.tolist()}"
        s2, r, done = _step(world, s, a, rng)
        agent.model.observe(s, a, r, s2, done)
        explorer.observe(s, a, r, s2, done)
        if done or s2 not in sub:
            return
        s = s2


def check_explorer(world, factory, spells=40):
    """An explorer acts with a Python int from A' in every closure state, learns from observe,
    says when it is settled (at once if it learns nothing, within `spells` if it learns) and
    then has a local policy on the closure in A' (with an action at the change if it learns)."""
    agent = _agent(world)
    rng = np.random.default_rng(1)
    region = _meet_the_change(world, agent)
    sub, ctx = region.sub, region.explorer.ctx
    actions = np.asarray(sub.actions)
    probe = factory(sub, ctx)  # asked in every closure state; a fresh one explores below
    for s in sub.closure.tolist():
        for _ in range(3):
            a = probe.act(int(s), rng)
            assert _valid_action(a, actions), f"act({s}) gave {a!r}, not an int of A' {actions.tolist()}"
    explorer = factory(sub, ctx)
    settled = False
    for _ in range(spells):
        _spell(world, agent, explorer, sub, rng)
        settled = explorer.settled()
        assert isinstance(settled, (bool, np.bool_)), f"settled() gave {settled!r}"
        if not explorer.learns:
            assert settled, "an explorer that learns nothing is settled at the first local goal"
        if settled:
            break
    assert settled, f"not settled after {spells} spells of exploration"
    policy = explorer.local_policy()
    closure = set(sub.closure.tolist())
    for s, a in policy.items():
        assert s in closure, f"local policy at {s}, outside the closure"
        assert _valid_action(a, actions), f"local policy at {s} is {a!r}, not an int of A'"
    if explorer.learns:
        assert world.centre in policy, "an explorer that learns has a local action where the change was seen"


@pytest.mark.parametrize("name", sorted(EXPLORERS))
def test_every_registered_explorer_keeps_the_contract(world, name):
    check_explorer(world, lambda sub, ctx: make_explorer(name, sub, ctx))


class OutOfMask(Explorer):
    def act(self, state, rng):
        return int(self.ctx.model.n_actions - 1)  # voxelhome's last action is not navigation


class NumpyAction(Explorer):
    def act(self, state, rng):
        return self.actions[0]  # a numpy integer, not an int


class NeverSettles(QLearningExplorer):
    def settled(self):
        return False


class LearnsNothingYetClaimsTo(Explorer):
    learns = True  # but has no local policy


class IgnoresObserve(QLearningExplorer):
    learns = True

    def observe(self, state, action, reward, next_state, done):
        """Learns nothing from what it sees, so it never knows it is done."""


class PolicyOutsideClosure(QLearningExplorer):
    def local_policy(self):
        return {**super().local_policy(), int(self.sub.frontier[0]): int(self.actions[0])}


class PatchesTheModel(QLearningExplorer):
    def observe(self, state, action, reward, next_state, done):
        self.ctx.model.observe(state, action, reward, next_state, done)  # only the agent may


class RewritesTheModel(QLearningExplorer):
    def observe(self, state, action, reward, next_state, done):
        self.ctx.model.tie = 0.0


def test_r_max_re_solves_m_prime_when_a_goal_it_was_solved_with_changes_value(world):
    """The default's goals are valued by the target model, whose values fall as it learns the
    way on is blocked; M' solved with the old values kept an agent pressing forward into a wall
    for a whole 7,920-step episode (claim 1's Minecraft-like runs). So a goal whose potential
    moved re-solves M' on the next step, whatever the step was."""
    agent = _agent(world)
    region = _meet_the_change(world, agent)
    explorer, sub = region.explorer, region.sub
    goals = np.array([x for x in sub.parent if x not in set(sub.closure.tolist())])
    assert goals.size and np.array_equal(np.sort(explorer._goals), np.sort(goals))
    solves = []
    real = explorer.refresh
    explorer.refresh = lambda: (solves.append(1), real())[-1]
    rng = np.random.default_rng(2)
    # a closure pair the target does as the source did, seen often: no reason of its own to re-solve
    for x in sub.closure.tolist():
        a = int(world.source.source_policy[x])
        if not agent.model.visited[x] or a not in set(sub.actions.tolist()):
            continue
        for _ in range(3):
            s2, r, done = _step(world, x, a, rng)
            agent.model.observe(x, a, r, s2, done)
        if not agent.model.patched[x, a] and s2 in sub and not done:
            break
    else:
        pytest.fail("no closure pair the target does as the source did")
    explorer.observe(x, a, r, s2, done)
    n = len(solves)
    explorer.observe(x, a, r, s2, done)
    assert len(solves) == n  # the pair alone re-solves nothing
    q_then = explorer.q.copy()
    agent.model.value[goals] -= 50.0  # what the target model learned meanwhile
    explorer.observe(x, a, r, s2, done)
    assert len(solves) == n + 1 and not np.array_equal(explorer.q, q_then)
    explorer.observe(x, a, r, s2, done)
    assert len(solves) == n + 1  # solved with the new values: nothing moved since


@pytest.mark.parametrize("broken, message", [
    (PatchesTheModel, "has no attribute 'observe'"),
    (RewritesTheModel, "read-only"),
    (OutOfMask, "not an int of A'"),
    (NumpyAction, "not an int of A'"),
    (NeverSettles, "not settled"),
    (IgnoresObserve, "not settled"),
    (LearnsNothingYetClaimsTo, "local action where the change"),
    (PolicyOutsideClosure, "outside the closure"),
])
def test_the_explorer_check_rejects_a_broken_explorer(world, broken, message):
    # Explorers read the target model through `ModelView` (the agent alone observes and patches).
    with pytest.raises((AssertionError, AttributeError), match=message):
        check_explorer(world, broken)


# -- composition ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def learned(world):
    """An agent that ran into the obstacle and solved the sub-space around it with R-MAX."""
    agent = _agent(world, composition="paper")
    region = _meet_the_change(world, agent)
    rng = np.random.default_rng(2)
    for _ in range(40):
        _spell(world, agent, region.explorer, region.sub, rng)
        if region.explorer.settled():
            break
    policy = region.solve()
    pi = world.source.source_policy
    assert policy.get(world.centre, pi[world.centre]) != pi[world.centre], "a detour is learned"
    return agent


def check_composition(world, agent, factory):
    """A composition gives a valid int action for every state; with nothing learned, the
    source's; inside a solved closure, the local policy or an action the target model rates
    best; `policy` is a valid action array; `replaced` lists closure states."""
    S, A = world.source.n_states, world.source.n_actions
    rng = np.random.default_rng(0)
    pi = np.asarray(world.source.source_policy, dtype=np.int64)
    fresh = _agent(world)
    comp = factory(fresh.model, pi)
    standable = np.flatnonzero(fresh.model.visited)
    for s in standable.tolist():
        a = comp.act(s, [], rng)
        assert a == pi[s], f"with nothing learned, act({s}) = {a!r}, not the source's {pi[s]}"
    comp = factory(agent.model, pi)
    for s in range(S):
        a = comp.act(s, agent.regions, rng)
        assert isinstance(a, int) and not isinstance(a, bool) and 0 <= a < A, f"act({s}) gave {a!r}"
    whole = np.asarray(comp.policy(agent.regions))
    assert whole.shape == (S,) and np.issubdtype(whole.dtype, np.integer), f"policy() gave {whole!r}"
    assert ((whole >= 0) & (whole < A)).all(), "policy() has invalid actions"
    for region in agent.regions:
        if region.exploring or not region.policy:
            continue
        closure = set(region.sub.closure.tolist())
        assert set(comp.replaced(region)) <= closure, "replaced() names states outside the closure"
        latest = {s for r in agent.regions if r is not region and r.id > region.id and not r.exploring
                  for s in r.policy}
        for s, local in region.policy.items():
            if s in latest:
                continue
            a = comp.act(s, agent.regions, rng)
            q = agent.model.q(s)
            assert a == local or q[a] >= q.max() - agent.model.tie, \
                f"in the closure, act({s}) = {a} is neither the local policy's {local} nor the model's best"


@pytest.mark.parametrize("name", COMPOSITIONS)
def test_every_composition_keeps_the_contract(world, learned, name):
    check_composition(world, learned, lambda model, pi: make_composition(name, model, pi))


class MinusOneOutside(PaperComposition):
    def act(self, state, regions, rng):
        inside = any(state in r.sub for r in regions)
        return super().act(state, regions, rng) if inside else -1


class SourceOnly(PlanningComposition):
    def act(self, state, regions, rng):
        return int(self.source_policy[state])  # never uses what was learned


class ExploresFromTheStart(PlanningComposition):
    def act(self, state, regions, rng):
        return int(rng.integers(self.model.n_actions))  # a valid action, but no jump start


@pytest.mark.parametrize("broken, message", [
    (MinusOneOutside, r"= -1|gave -1"),
    (SourceOnly, "neither the local policy"),
    (ExploresFromTheStart, "not the source's"),
])
def test_the_composition_check_rejects_a_broken_composition(world, learned, broken, message):
    with pytest.raises(AssertionError, match=message):
        check_composition(world, learned, broken)


# -- potential ------------------------------------------------------------------------------

def check_potential(world, agent, phi):
    """A potential maps an int array of states to a finite float array of its shape, each entry
    depending on its state alone, and so orders the frontier (local goals highest first)."""
    states = np.flatnonzero(agent.model.visited)
    out = np.asarray(phi(states))
    assert out.shape == states.shape, f"potential of {states.shape} states has shape {out.shape}"
    assert np.issubdtype(out.dtype, np.floating) and np.isfinite(out).all(), "potential is not finite"
    empty = np.asarray(phi(np.zeros(0, dtype=np.int64)))
    assert empty.shape == (0,), "potential of no states is not empty"
    alone = np.array([float(np.asarray(phi(np.array([s])))[0]) for s in states[:: 7]])
    assert np.array_equal(alone, out[:: 7]), "a state's potential depends on the rest of the batch"
    sub = extract_subspace(agent.reach, world.centre, 2, agent.actions, phi)
    goals = np.asarray(phi(sub.local_goals))
    assert np.array_equal(goals, sub.potentials) and (np.diff(goals) <= 0).all(), "frontier not ordered"


def _potential(agent, name, world):
    value = agent.model.value if name == "target_value" else agent.source_value
    return make_potential(name, value=value, env=world.target)


@pytest.mark.parametrize("name", POTENTIALS)
def test_every_potential_keeps_the_contract(world, name):
    agent = _agent(world)
    check_potential(world, agent, _potential(agent, name, world))


@pytest.mark.parametrize("broken, message", [
    (lambda v: lambda s: np.where(np.asarray(s) % 5 == 0, np.nan, v[np.asarray(s, dtype=np.int64)]), "not finite"),
    (lambda v: lambda s: v[np.asarray(s, dtype=np.int64)][:1], "has shape"),
    (lambda v: lambda s: v[np.asarray(s, dtype=np.int64)] - v[np.asarray(s, dtype=np.int64)].mean()
     if len(s) else np.zeros(0), "rest of the batch"),
])
def test_the_potential_check_rejects_a_broken_potential(world, broken, message):
    agent = _agent(world)
    with pytest.raises(AssertionError, match=message):
        check_potential(world, agent, broken(agent.source_value))


# -- change signal --------------------------------------------------------------------------

class _BocpdSignal:
    def __init__(self):
        self.d = BOCPD(DetectorSettings())

    def prime(self, history):
        self.d.prime(history)

    def read(self, x):
        r = self.d.update(x)
        return r.probability, r.detected


class _BankSignal(_BocpdSignal):
    def __init__(self):
        self.d = DetectorBank(DetectorSettings(), n_states=20)

    def prime(self, history):
        self.d.prime(11, history)

    def read(self, x):
        r = self.d.update(11, x)
        return r.probability, r.detected


class _MonitorSignal:
    """`ChangeMonitor.watch` and `check` at one state, primed from a stand-in source."""

    def __init__(self):
        self.state = 3

    def prime(self, history):
        S = 8
        source = SimpleNamespace(n_states=S, n_actions=1, sensor_values=np.zeros(S),
                                 sensor_history=lambda s: np.asarray(history, dtype=float)[:, None])
        slices = SimpleNamespace(k=1, pose_states=lambda s: np.array([s]))
        self.m = ChangeMonitor(source, slices, ("bocpd",), DetectorSettings())

    def read(self, x):
        change = self.m.check(self.state - 1, 0, self.state, False, np.array([x]), Verdict.EXPECTED)
        if change is not None:
            assert change.state == self.state and change.signal == "bocpd", f"change placed at {change}"
        return self.m.probability(self.state), change is not None


class _MisplacedMonitor(_MonitorSignal):
    """Reports the change where the agent came from, not where the readings shifted."""

    def prime(self, history):
        super().prime(history)
        check = self.m.check
        self.m.check = lambda s, *rest: (lambda c: c and c._replace(state=s))(check(s, *rest))


SIGNALS = {"bocpd": _BocpdSignal, "bank": _BankSignal, "monitor": _MonitorSignal}


def check_signal(make, delay=6, seed=0):
    """A signal primed with the source's readings reports no change in a stationary stream and
    reports one within `delay` readings once the readings shift; probabilities lie in [0, 1]."""
    rng = np.random.default_rng(seed)
    level, sigma = 3.5, 0.1
    sig = make()
    sig.prime(level + sigma * rng.standard_normal(5))
    for i in range(300):
        p, fired = sig.read(float(level + sigma * rng.standard_normal()))
        assert 0.0 <= p <= 1.0, f"probability {p!r}"
        assert not fired, f"a change reported in a stationary stream at reading {i}"
    for i in range(delay):
        p, fired = sig.read(float(level - 2.0 + sigma * rng.standard_normal()))
        assert 0.0 <= p <= 1.0, f"probability {p!r}"
        if fired:
            return
    raise AssertionError(f"no change reported within {delay} readings of a shift")


@pytest.mark.parametrize("name", sorted(SIGNALS))
@pytest.mark.parametrize("seed", [0, 1])
def test_every_change_signal_keeps_the_contract(name, seed):
    check_signal(SIGNALS[name], seed=seed)


class _NeverFires(_BocpdSignal):
    def read(self, x):
        return self.d.update(x).probability, False


class _AlwaysFires(_BocpdSignal):
    def read(self, x):
        return 1.0, True


class _SlowToFire(_BocpdSignal):
    def __init__(self):
        self.d = BOCPD(DetectorSettings(confirm=12, window=15))


@pytest.mark.parametrize("broken, message", [
    (_NeverFires, "no change reported"),
    (_AlwaysFires, "stationary stream"),
    (_SlowToFire, "no change reported"),
    (_MisplacedMonitor, "change placed at"),
])
def test_the_signal_check_rejects_a_broken_signal(broken, message):
    with pytest.raises(AssertionError, match=message):
        check_signal(broken)


def test_the_model_signal_reports_a_new_outcome_once_where_it_led():
    source = SimpleNamespace(n_states=8, n_actions=1, sensor_values=np.zeros(8),
                             sensor_history=lambda s: np.zeros((0, 1)))
    slices = SimpleNamespace(k=1, pose_states=lambda s: np.array([s]))
    m = ChangeMonitor(source, slices, ("model",), None)
    none = np.zeros(0)
    assert m.check(1, 0, 2, False, none, Verdict.EXPECTED) is None
    change = m.check(1, 0, 5, False, none, Verdict.NEW_SUCCESSOR)
    assert change is not None and change.signal == "model" and change.state == 5
    assert m.check(1, 0, 5, False, none, Verdict.NEW_SUCCESSOR) is None, "one alarm per new outcome"
    ended = m.check(4, 0, 6, True, none, Verdict.NEW_ARRIVAL)
    assert ended is not None and ended.state == 4, "a change that ended the episode is placed where it came from"
