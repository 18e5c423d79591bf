"""SEAPoT as the paper describes it (`SeapotConfig.paper()`, method `seapot-paper`): each of
the readings docs/paper.md gives, pinned by a run that goes wrong without it."""

from __future__ import annotations

import dataclasses
import sys

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.events import EventBus, EventRecorder
from seapot.exceptions import ConfigError
from seapot.registry import make_agent, parse_params
from seapot.source import SourceKnowledge
from seapot.target_model import TargetModel
from seapot.transfer import NoSubspaceConfig, PaperSeapotConfig, SeapotAgent, SeapotConfig

STUDY = {"kind": "navigate", "goal": "study"}


def _doorway_case():
    """The household, navigate to the study from (2, 7, east), the doorway (4, 6) shut."""
    kwargs = {"house": "household", "task": STUDY, "start": (2, 7, 1)}
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kwargs), np.random.default_rng(0))
    target = gym.make("voxelhome/House-v0", **kwargs)
    target.unwrapped.world.place(4, 6)
    return source, target


def _run(config: SeapotConfig, episodes: int, seed: int = 0, case=_doorway_case):
    source, env = case()
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    agent = SeapotAgent(source, config=config, rng=np.random.default_rng(seed), bus=bus, env=env)
    driver = Driver(env, agent, bus=bus, seed=seed)
    returns = [driver.run_episode()[0] for _ in range(episodes)]
    return returns, rec, agent


def test_the_registered_methods_are_the_configs():
    fields = dataclasses.asdict
    assert fields(PaperSeapotConfig()) == fields(SeapotConfig.paper())
    assert fields(parse_params("seapot-paper", {"n": 4})) == fields(SeapotConfig.paper(n=4))
    assert fields(parse_params("no_subspace", {})) == fields(SeapotConfig(signals=(), widen=None))
    assert NoSubspaceConfig().active_epsilon == 0.0
    with pytest.raises(ConfigError, match="target_model=False needs composition='paper'"):
        SeapotConfig(target_model=False)
    with pytest.raises(ConfigError, match="active_per must be"):
        SeapotConfig(active_per="episode")


def test_no_subspace_never_extracts_one_but_learns_the_change():
    returns, rec, agent = _run(NoSubspaceConfig(), episodes=3)
    assert not agent.regions and not rec.of("subspace_extracted")
    assert returns[-1] > -100  # patching and planning alone get round the shut doorway


def test_the_local_policy_is_the_solved_learned_subspace():
    # "The agent solves this smaller MDP to obtain a local policy": in the learned M' only the
    # pairs tried are known, so the local policy never picks an action it never tried there
    # (R-MAX's optimistic argmax would: untried pairs are worth the bound).
    _, rec, agent = _run(SeapotConfig.paper(active_epsilon=0.0), episodes=2)
    solved = [r for r in agent.regions if r.policy]
    assert solved
    seen = agent.model.experience.seen
    for region in solved:
        for s, a in region.policy.items():
            assert seen.total[s, a] >= 1, f"local action {a} at {s} was never tried"


def test_active_exploration_is_drawn_once_per_cycle():
    # Algorithm 1, line 3: one draw per cycle (an episode's start, then after each composed
    # policy), however long the cycle; per step it would fire at nearly every step.
    kwargs = {"house": "household", "task": STUDY, "start": (2, 7, 1)}
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kwargs), np.random.default_rng(0))
    counts = {}
    for per in ("cycle", "step"):
        env = gym.make("voxelhome/House-v0", **kwargs)  # nothing changed
        bus, rec = EventBus(), EventRecorder()
        bus.subscribe(rec)
        agent = SeapotAgent(source, SeapotConfig.paper(active_epsilon=0.3, active_per=per),
                            rng=np.random.default_rng(0), bus=bus, env=env)
        driver = Driver(env, agent, bus=bus, seed=0)
        for _ in range(3):
            driver.run_episode()
        active = [e for e in rec.of("change_detected") if e.signal == "active"]
        solved = rec.of("local_policy_solved")
        counts[per] = len(active)
        if per == "cycle":
            assert 1 <= len(active) <= 3 + len(solved)
    assert counts["step"] > 2 * counts["cycle"], counts


def test_a_change_met_again_regrows_the_subspace():
    # The paper's remedy: the local policy hands the agent to a source policy that leads back
    # into the shut doorway; meeting it again extracts a larger sub-space there.
    _, rec, agent = _run(SeapotConfig.paper(active_epsilon=0.0), episodes=1)
    again = [e for e in rec.of("change_detected") if e.signal == "again"]
    sizes = [e.n for e in rec.of("subspace_extracted")]
    assert again, "the change was met again"
    assert max(sizes) > 3, f"n grew from 3: {sizes}"
    _, rec, _ = _run(SeapotConfig.paper(active_epsilon=0.0, regrow=False), episodes=1)
    assert max(e.n for e in rec.of("subspace_extracted")) == 3


def test_the_paper_variant_reads_nothing_of_the_target_model(monkeypatch):
    # With target_model=False the model may hold anything: the run is the same.
    config = SeapotConfig.paper()
    baseline, _, _ = _run(config, episodes=2, seed=3)

    def scrambled_init(self, *args, **kwargs):
        original_init(self, *args, **kwargs)
        noise = np.random.default_rng(9)
        self.arrays.rsa[:] = noise.normal(0, 50, self.arrays.rsa.shape)
        self.value[:] = noise.normal(0, 50, self.value.shape)

    def refuse(self, *args, **kwargs):
        raise AssertionError("the paper's variant asked the target model for a greedy action")

    original_init = TargetModel.__init__
    monkeypatch.setattr(TargetModel, "__init__", scrambled_init)
    monkeypatch.setattr(TargetModel, "greedy", refuse)
    scrambled, _, _ = _run(config, episodes=2, seed=3)
    assert scrambled == baseline


def test_seapot_paper_is_one_make_agent_call():
    source, env = _doorway_case()
    agent = make_agent("seapot-paper", env, source=source, seed=0)
    assert dataclasses.asdict(agent.config) == dataclasses.asdict(SeapotConfig.paper())


def test_explorer_lookups_match_numpy():
    """M' is rebuilt on every re-solve; its look-up table and widening stand in for isin and pad."""
    from seapot.explorers import _member, _widened

    rng = np.random.default_rng(0)
    states, of = rng.integers(50, size=30), rng.integers(50, size=7)
    assert (_member(states, of, 50) == np.isin(states, of)).all()
    x = rng.random((4, 3, 2))
    assert np.array_equal(_widened(x, 5), np.pad(x, ((0, 0), (0, 0), (0, 3))))
    assert _widened(x, 2) is x


def test_compiled_subspace_rows_match_the_numpy_formulas():
    """`_assemble` and `_empirical_rows` build M' in one pass each; these are the array
    formulas they replace, on random rows (forbidden actions, replaced pairs, bonuses,
    successors outside M', known pairs with outcomes that end the episode)."""
    from seapot.explorers import _assemble, _empirical_rows

    rng = np.random.default_rng(1)
    L, A, K, S, n = 7, 4, 3, 20, 5
    parent = rng.choice(S, L, replace=False)
    lut = np.full(S, -1, np.int64)
    lut[parent] = np.arange(L)
    succ_p = rng.integers(S, size=(L, A, K)).astype(np.int64)
    cont, rsa = rng.random((L, A, K)), rng.normal(size=(L, A))
    replaced, bonus = rng.random((L, A)) < 0.3, np.where(rng.random((L, A)) < 0.3, rng.random((L, A)), 0.0)
    allowed = np.array([True, True, False, True])
    succ, c, r, pc, pr, hop = _assemble(succ_p, cont, rsa, replaced, bonus, allowed, 9.0, lut)
    ref_rsa = np.where(allowed[None, :], rsa, -np.inf)
    rep = replaced & allowed[None, :]
    succ_l = lut[succ_p]
    assert np.array_equal(hop, rep | ((bonus > 0) & allowed[None, :]))
    assert np.array_equal(pr, ref_rsa)
    assert np.array_equal(r, np.where(rep, 9.0, ref_rsa + np.where(allowed[None, :], bonus, 0.0)))
    assert np.array_equal(pc, np.where(succ_l >= 0, cont, 0.0))
    assert np.array_equal(c, np.where(succ_l >= 0, np.where(rep[:, :, None], 0.0, cont), 0.0))
    assert np.array_equal(succ, np.maximum(succ_l, 0))

    s_succ = rng.integers(S, size=(S, A, n)).astype(np.int32)
    s_count = rng.integers(0, 4, size=(S, A, n))
    s_done = rng.random((S, A, n)) < 0.3
    total = np.maximum(s_count[parent].sum(axis=2), 1)
    known = rng.random((L, A)) < 0.5
    e_succ, e_cont = _empirical_rows(s_succ, s_count, s_done, total, parent, known, succ_p, cont)
    pad = ((0, 0), (0, 0), (0, n - K))
    k3 = known[:, :, None]
    assert np.array_equal(e_succ, np.where(k3, s_succ[parent], np.pad(succ_p, pad)))
    p = np.where(s_done[parent], 0.0, s_count[parent] / total[:, :, None])
    assert np.array_equal(e_cont, np.where(k3, p, np.pad(cont, pad)))


@pytest.mark.parametrize("empirical, opened", [(True, False), (True, True), (False, True), (False, False)])
def test_m_prime_under_classic_optimism_in_one_call_is_the_numpy_path(empirical, opened):
    """`_bound_m_prime` builds the paper's M' in one compiled pass; here against the numpy
    path it replaces (the target model's rows, `known_mask`, `_empirical`, `optimism`,
    `_assemble`) on random rows: new ground, outcomes that end the episode, pairs the source
    saw stay put, patched pairs, successors outside M'."""
    from types import SimpleNamespace

    from seapot.explorers import _assemble, _bound_m_prime, _empirical, optimism

    rng = np.random.default_rng(2)
    L, A, K, S, n = 9, 4, 3, 24, 5
    parent = rng.choice(S, L, replace=False)
    lut = np.full(S, -1, np.int64)
    lut[parent[:6]] = np.arange(6)  # three parent states are not in M' yet
    arrays = SimpleNamespace(succ=rng.integers(S, size=(S, A, K)).astype(np.int32), cont=rng.random((S, A, K)),
                             rsa=rng.normal(size=(S, A)))
    count = rng.integers(0, 3, size=(S, A, n))
    succ_seen = rng.integers(S, size=(S, A, n)).astype(np.int32)
    succ_seen[parent[0], 1, 0] = parent[0]  # a pair seen to stay put
    seen = SimpleNamespace(succ=succ_seen, count=count, done=rng.random((S, A, n)) < 0.2, total=count.sum(axis=2),
                           reward_sum=rng.normal(size=(S, A, n)) * (count > 0))
    src_succ = rng.integers(S, size=(S, A, K)).astype(np.int32)
    src_succ[parent, :, 0] = parent[:, None]  # the source saw these stay put, with probability p[..., 0]
    src_prob = rng.dirichlet(np.ones(K), size=(S, A))
    visited = rng.random(S) < 0.7
    model = SimpleNamespace(arrays=arrays, seen=seen, visited=visited, src_succ=src_succ, src_prob=src_prob,
                            patched=rng.random((S, A)) < 0.2, m_new=2,
                            known_mask=lambda states, m: seen.total[states] >= np.where(visited[states], m, 2)[:, None])
    ctx = SimpleNamespace(model=model, optimism="bound", opened=opened, m=1)
    allowed = np.array([True, False, True, True])

    succ_p, cont, rsa = arrays.succ[parent].astype(np.int64), arrays.cont[parent].copy(), arrays.rsa[parent].copy()
    known = model.known_mask(parent, 1)
    if empirical:
        succ_p, cont, rsa = _empirical(seen, parent, K, known, succ_p, cont, rsa)
    replaced, bonus = optimism(ctx, parent, ~known)
    want = _assemble(succ_p, cont, rsa, replaced, bonus, allowed, 7.5, lut)
    got = _bound_m_prime(parent, arrays.succ, arrays.cont, arrays.rsa, visited, 1, 2, empirical, seen.succ,
                         seen.count, seen.done, seen.total, seen.reward_sum, opened, src_succ, src_prob,
                         model.patched, allowed, 7.5, lut)
    assert 0 < known.sum() < known.size and (replaced & known).any() == opened
    for name, a, b in zip(("succ", "cont", "rsa", "plain cont", "plain rsa", "hopeful", "known"), got, (*want, known)):
        assert a.dtype == b.dtype and np.array_equal(a, b), name


def test_new_successors_are_np_unique_of_the_live_ones_outside_m_prime():
    from seapot.explorers import _new_successors

    rng = np.random.default_rng(3)
    S, A, K = 40, 5, 3
    succ = rng.integers(S, size=(S, A, K)).astype(np.int32)
    weight = np.where(rng.random((S, A, K)) < 0.6, rng.random((S, A, K)), 0.0)
    closure, actions = rng.choice(S, 8, replace=False), np.array([0, 2, 3])
    lut = np.where(rng.random(S) < 0.5, 1, -1)
    live = succ[closure][:, actions][weight[closure][:, actions] > 0]
    want = np.unique(live)
    want = want[lut[want] < 0]
    got = _new_successors(closure, actions, succ, weight, lut)
    assert want.size > 3 and np.array_equal(got, want)


def test_the_paper_variant_builds_m_prime_in_one_call_and_runs_as_before(monkeypatch):
    from seapot import explorers

    calls = []
    fast = explorers._bound_m_prime

    def spy(*args):
        calls.append(bool(args[13]))  # opened
        return fast(*args)

    def removed_case():  # the doorway open in the target, shut in the source: the view opens up
        kwargs = {"house": "household", "task": STUDY, "start": (2, 7, 1)}
        world = gym.make("voxelhome/House-v0", **kwargs)
        world.unwrapped.world.place(4, 6)
        source = SourceKnowledge.from_model(world, np.random.default_rng(0))
        return source, gym.make("voxelhome/House-v0", **kwargs)

    monkeypatch.setattr(explorers, "_bound_m_prime", spy)
    runs = [_run(PaperSeapotConfig(), 4)[0], _run(PaperSeapotConfig(), 4, case=removed_case)[0]]
    assert calls and any(calls)
    monkeypatch.setattr(explorers.RMaxExplorer, "_compiled_rows", lambda self: False)
    n = len(calls)
    assert runs == [_run(PaperSeapotConfig(), 4)[0], _run(PaperSeapotConfig(), 4, case=removed_case)[0]]
    assert len(calls) == n


def test_the_regions_lookups_agree_with_a_scan_at_every_step():
    # The agent keeps which solved closures hold each state and the composed local policies
    # between phase changes (`seapot.region.Regions`) instead of scanning every region each
    # step; a change that is not reported would leave a stale look-up behind.
    source, env = _doorway_case()
    agent = SeapotAgent(source, config=SeapotConfig.paper(), rng=np.random.default_rng(3), env=env)
    observe, checked = agent.observe, []

    def checked_observe(*args):
        observe(*args)
        regions = agent.regions
        for s in {int(args[0]), int(args[3])} | set(agent.monitor.changed):
            scan = {r.id for r in regions if r.phase.value == "solved" and s in r.sub}
            assert {r.id for r in regions.solved_holding(s)} == scan
        composed = {}
        for r in regions:
            if not r.exploring:
                composed.update(r.policy)
        assert regions.composed() == composed
        assert regions.open == [r for r in regions if r.exploring]
        checked.append(len(regions))

    agent.observe = checked_observe
    driver = Driver(env, agent, seed=3)
    for _ in range(8):
        driver.run_episode()
    assert max(checked) >= 3 and sum(1 for r in agent.regions if r.policy) >= 2


def test_under_the_paper_rule_m_prime_is_solved_once_a_refresh(monkeypatch):
    # The solve without optimism only feeds `settled()`, which the paper's rule (stop at the
    # first local goal) never asks: it is left until asked, and so never made here.
    from seapot import explorers, planning

    calls = {"solve": 0, "refresh": 0, "policy": 0}
    solve, refresh, local = planning.value_iteration, explorers.RMaxExplorer.refresh, explorers.RMaxExplorer.local_policy

    def counted(name, fn):
        def wrapper(*args, **kw):
            if name != "solve" or sys._getframe(1).f_code.co_filename == explorers.__file__:
                calls[name] += 1
            return fn(*args, **kw)
        return wrapper

    monkeypatch.setattr(planning, "value_iteration", counted("solve", solve))
    monkeypatch.setattr(explorers.RMaxExplorer, "refresh", counted("refresh", refresh))
    monkeypatch.setattr(explorers.RMaxExplorer, "local_policy", counted("policy", local))
    _, _, agent = _run(SeapotConfig.paper(active_epsilon=0.0), episodes=2)
    assert calls["refresh"] > 5 and any(r.policy for r in agent.regions)
    assert calls["solve"] == calls["refresh"] + calls["policy"]
    explorer = agent.regions[0].explorer
    gap = explorer.gap  # asked: solved then, and the same as solving at once
    assert np.isfinite(gap) and gap >= -1e-9


def test_the_stopping_rule_is_a_field_of_its_own():
    # Algorithm 1's "until g' in G' reached" is `stop`, not a consequence of the composition:
    # under the planning composition, stop="first_goal" ends exploring at the first local
    # goal, and under the paper's composition stop="settled" waits for the explorer's rule.
    assert SeapotConfig.paper().stops_at_first_goal and not SeapotConfig().stops_at_first_goal
    assert SeapotConfig(composition="paper").stops_at_first_goal  # None: by the composition
    assert SeapotConfig(stop="first_goal").stops_at_first_goal
    assert not SeapotConfig.paper(stop="settled").stops_at_first_goal
    with pytest.raises(ConfigError, match="stop must be"):
        SeapotConfig(stop="never")

    def solved(config):
        return len(_run(config, episodes=3)[1].of("local_policy_solved"))

    # The default with classic optimism is still exploring its one sub-space after 3
    # episodes; stopping at the first local goal solves it. The paper's SEAPoT waiting for
    # R-MAX to settle solves fewer of its sub-spaces (3 against 7).
    assert solved(SeapotConfig(optimism="bound")) == 0
    assert solved(SeapotConfig(optimism="bound", stop="first_goal")) == 1
    paper = SeapotConfig.paper(active_epsilon=0.0)
    assert solved(dataclasses.replace(paper, stop="settled")) < solved(paper)
