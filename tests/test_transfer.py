"""The SEAPoT agent end to end: jump start, completion, staying in its sub-space, shortcuts."""

from __future__ import annotations

import dataclasses
import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.run.session import start_run
from seapot.events import EventBus, EventRecorder
from seapot.exceptions import ConfigError
from seapot.baselines.no_transfer import NoTransfer
from seapot.rmax import RMaxConfig
from seapot.source import SourceKnowledge
from seapot.transfer import SeapotAgent, SeapotConfig

HOUSEHOLD_BLOCKED = [(6, 8), (7, 8), (8, 8)]  # a bench across the study's walkway
MINECRAFT_SOFA = [(29, 16), (29, 17), (29, 18)]  # the sofa moved across the bathroom


def _target(env_id: str, cells, block="obstacle"):
    env = gym.make(env_id)
    for x, y in cells:
        env.unwrapped.world.place(x, y, block)
    return env


def _run(env_id, cells, method, seed, episodes, block="obstacle", config=SeapotConfig()):
    source = SourceKnowledge.from_model(gym.make(env_id), np.random.default_rng(0))
    env = _target(env_id, cells, block)
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    rng = np.random.default_rng(seed)
    if method == "seapot":
        agent = SeapotAgent(source, config=config, rng=rng, bus=bus, env=env)
    else:
        agent = NoTransfer(env.unwrapped.n_states, 5, RMaxConfig(), rng)
    driver = Driver(env, agent, bus=bus, seed=100 + seed)
    results = [driver.run_episode() for _ in range(episodes)]
    return results, rec, agent


@pytest.mark.parametrize(
    "env_id, cells, block, margin",
    [
        ("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "obstacle", 200),
        ("voxelhome/Household-v0", HOUSEHOLD_BLOCKED, "obstacle", 1000),
        ("voxelhome/MinecraftNav-v0", MINECRAFT_SOFA, "sofa", 1000),
    ],
)
def test_jump_start_and_completion_with_added_obstacles(env_id, cells, block, margin):
    seeds = (0, 1, 2)
    seapot_first, rmax_first = [], []
    for seed in seeds:
        results, rec, agent = _run(env_id, cells, "seapot", seed, episodes=10, block=block)
        assert all(done for _, _, done in results), "SEAPoT completes every episode"
        seapot_first.append(results[0][0])
        rmax_results, _, _ = _run(env_id, cells, "rmax", seed, episodes=1)
        rmax_first.append(rmax_results[0][0])
    assert np.mean(seapot_first) - np.mean(rmax_first) > margin, (seapot_first, rmax_first)


@pytest.mark.parametrize("env_id, cells, block", [
    ("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "obstacle"),
    ("voxelhome/MinecraftNav-v0", MINECRAFT_SOFA, "sofa"),
])
def test_exploration_stays_in_closure_and_frontier(env_id, cells, block):
    results, rec, agent = _run(env_id, cells, "seapot", 0, episodes=10, block=block)
    extracted = {e.subspace_id: e for e in rec.of("subspace_extracted")}
    steps = rec.of("exploration_step")
    assert extracted and steps, "the obstacles should be met and explored around"
    for e in steps:
        sub = extracted[e.subspace_id]
        assert e.state in sub.closure
        assert e.next_state in sub.closure or e.next_state in sub.frontier
    for sub in extracted.values():
        assert set(sub.local_goals) == set(sub.frontier)
        assert list(sub.potentials) == sorted(sub.potentials, reverse=True)


def test_events_explain_the_run():
    results, rec, agent = _run("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "seapot", 0, episodes=5)
    kinds = [e.kind for e in rec.events]
    for kind in ("change_detected", "subspace_extracted", "exploration_step", "local_policy_solved",
                 "policy_composed", "episode_end", "step"):
        assert kind in kinds
    first_change = kinds.index("change_detected")
    assert kinds[first_change + 1] == "subspace_extracted"
    solved = rec.of("local_policy_solved")
    composed = rec.of("policy_composed")
    assert len(composed) >= len(solved)  # one per solve, and refreshes between episodes
    assert sum(e.exploration_steps for e in solved) <= agent.exploration_steps
    assert all(e.to_dict()["kind"] == e.kind for e in rec.events[:50])


def test_second_visit_costs_no_exploration():
    # The same change met from the same start every episode: it is explored the first time;
    # what follows (slips into poses not met yet) costs less than that, pooled over seeds.
    kwargs = {"house": "household", "task": {"kind": "navigate", "goal": "study"}, "start": (2, 7, 1)}
    source = SourceKnowledge.from_model(gym.make("voxelhome/House-v0", **kwargs), np.random.default_rng(0))
    first = later = 0
    for seed in range(3):
        env = gym.make("voxelhome/House-v0", **kwargs)
        env.unwrapped.world.place(4, 6)
        bus, rec = EventBus(), EventRecorder()
        bus.subscribe(rec)
        agent = SeapotAgent(source, SeapotConfig(), rng=np.random.default_rng(seed), bus=bus, env=env)
        driver = Driver(env, agent, bus=bus, seed=seed)
        for _ in range(20):
            driver.run_episode()
        steps = [e.episode for e in rec.of("exploration_step")]
        first += steps.count(0)
        later += len(steps) - steps.count(0)
    assert first > 0 and later < first, (first, later)


@pytest.mark.parametrize("explorer", ["rmax", "qlearning", "random", "epsilon_greedy"])
def test_every_explorer_completes(explorer):
    results, rec, agent = _run("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "seapot", 0, episodes=8,
                               config=SeapotConfig(explorer=explorer))
    assert all(done for _, _, done in results)
    assert rec.of("exploration_step")


def _removed_obstacle_run(seed: int, episodes: int, epsilon: float):
    kwargs = dict(house="household", task={"kind": "navigate", "goal": "study"}, start=(2, 7, 1))
    source_env = gym.make("voxelhome/House-v0", **kwargs)
    source_env.unwrapped.world.place(4, 6)  # the doorway was blocked when the source was learned
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    env = gym.make("voxelhome/House-v0", **kwargs)  # ...and is open in the target
    agent = SeapotAgent(source, config=SeapotConfig(active_epsilon=epsilon), rng=np.random.default_rng(seed), env=env)
    driver = Driver(env, agent, seed=seed)
    results = [driver.run_episode() for _ in range(episodes)]
    # The composed policy's path from the start in a slip-free copy of the target.
    det = gym.make("voxelhome/House-v0", **kwargs, slip=0.0)
    _, info = det.reset(seed=0)
    pi, s = agent.composed_policy(), info["state"]
    for n in range(1, 101):
        _, _, term, _, info = det.step(int(pi[s]))
        s = info["state"]
        if term:
            break
    return results, n


def test_a_removed_obstacle_seen_by_the_sensor_opens_the_shortcut():
    # Through the reopened doorway the goal is 15 steps away; the source's way round takes 26.
    # The distance sensor reads farther at the doorway: where the view opened up, moves the
    # source saw stay put are tried again (a slip does not count as trying). Without that,
    # no seed finds the doorway.
    for seed in range(3):
        results, path = _removed_obstacle_run(seed=seed, episodes=30, epsilon=0.0)
        assert all(done for _, _, done in results)
        assert path <= 18, (seed, path)


def test_active_exploration_completes_and_finds_the_shortcut_too():
    found, completed = [], []
    for seed in range(3):
        results, path = _removed_obstacle_run(seed=seed, episodes=60, epsilon=0.1)
        completed += [done for _, _, done in results]
        found.append(path <= 18)
    assert np.mean(completed) >= 0.99, completed.count(False)
    assert all(found), found


def test_pick_and_place_round_a_block_beside_the_item():
    # Found in the viewer: a block dropped next to the kitchen, where the item lies, while the
    # agent walks there. The item can only be reached from below; picking it up is an action
    # the navigation sub-space does not have, so the states where the source policy picks up
    # must be local goals (exits), or exploration never ends. Over four seeds (one seed's few
    # episodes swing by a hundred with the slips): every episode ends well inside the step
    # limit, and the late episodes are worth far more than the unadapted source policy's
    # (about -820 here; the optimum is about -25).
    late, longest = [], 0
    for seed in range(4):
        env = gym.make("voxelhome/House-v0", house="household", start=(2, 7, 0),
                       task={"kind": "pick_and_place", "source": "kitchen", "destination": "study"})
        agent = SeapotAgent(SourceKnowledge.from_model(env, np.random.default_rng(0)), config=SeapotConfig(),
                            rng=np.random.default_rng(seed), env=env)
        driver = Driver(env, agent, seed=seed)
        results, placed = [], False
        for _ in range(8):
            driver.reset()
            while not driver.done:
                if not placed and driver.t >= 12 and env.unwrapped.cell != 1:  # not on the agent
                    env.unwrapped.world.place(1, 0)
                    placed = True
                driver.step()
            results.append((driver.total_reward, driver.t))
        longest = max(longest, max(t for _, t in results))
        late += [r for r, _ in results[-4:]]
    assert longest < 400, longest
    assert np.mean(late) > -100, late


def test_change_probability_follows_the_readings():
    results, rec, agent = _run("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "seapot", 0, episodes=3)
    sensed = [e for e in rec.of("change_detected") if e.signal == "bocpd"]
    assert sensed, "the bench is seen by the distance sensor"
    threshold = agent.monitor.detector.settings.threshold
    assert all(e.probability >= threshold for e in sensed)
    # Probabilities are per state: states read since the source was learned, and unchanged,
    # stay quiet; a state never read reports 0.
    quiet = [agent.change_probability(s) for s in agent.monitor.last_probability if s not in agent.changed]
    assert quiet and np.median(quiet) < 0.1
    assert max(agent.change_probability(e.state) for e in sensed) > np.median(quiet)
    assert agent.change_probability(10**6) == 0.0


def test_model_optimism_explores_less_round_a_sofa_seen_from_afar():
    cells = [(26, 17), (27, 17), (28, 17)]
    steps = {}
    for optimism in ("bound", "model"):
        results, rec, agent = _run("voxelhome/MinecraftNav-v0", cells, "seapot", 0, episodes=8, block="sofa",
                                   config=SeapotConfig(optimism=optimism))
        assert all(done for _, _, done in results)
        steps[optimism] = agent.exploration_steps
    assert steps["model"] < steps["bound"], steps


def test_config_errors():
    with pytest.raises(ConfigError, match="explorer"):
        SeapotConfig(explorer="teleport")
    with pytest.raises(ConfigError, match="n must be"):
        SeapotConfig(n=0)
    with pytest.raises(ConfigError, match="signals"):
        SeapotConfig(signals=("bocpd", "telepathy"))
    with pytest.raises(ConfigError, match="optimism"):
        SeapotConfig(optimism="hope")
    with pytest.raises(ConfigError, match="composition"):
        SeapotConfig(composition="glue")
    with pytest.raises(ConfigError, match="active_epsilon"):
        SeapotConfig(active_epsilon=1.5)
    with pytest.raises(ConfigError, match="m_new"):
        SeapotConfig(m_new=-1)
    with pytest.raises(ConfigError, match="detector has no setting"):
        SeapotConfig(detector={"treshold": 0.5})
    with pytest.raises(ConfigError, match="threshold"):
        SeapotConfig(detector={"threshold": 2.0})


def test_detector_settings_reach_the_bank():
    env = _target("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED)
    source = SourceKnowledge.from_model(gym.make("voxelhome/HouseholdNav-v0"), np.random.default_rng(0))
    agent = SeapotAgent(source, SeapotConfig(detector={"threshold": 0.9, "window": 20, "run_cap": 24}),
                        rng=np.random.default_rng(0), env=env)
    settings = agent.monitor.detector.settings
    assert (settings.threshold, settings.window, settings.run_cap) == (0.9, 20, 24)
    # The prior is still scaled to the env's distance sensor.
    assert settings.prior == SeapotAgent(source, rng=np.random.default_rng(0), env=env).monitor.detector.settings.prior
    assert SeapotAgent(source, SeapotConfig(signals=("model",)), rng=np.random.default_rng(0),
                       env=env).monitor.detector is None


def _frozenlake_with_wall(wall_cells):
    """FrozenLake 8x8 (not slippery) whose moves into `wall_cells` bounce back, like a new wall."""
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False)
    P = env.unwrapped.P
    for s in range(64):
        for a in range(4):
            P[s][a] = [(p, s if s2 in wall_cells else s2, r, d) for p, s2, r, d in P[s][a]]
    return env


def test_seapot_on_a_plain_discrete_env():
    # No sensor here: the model signal (a move that did not happen) finds the change.
    source_env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False)
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    path, s = [], 0
    for _ in range(14):  # the source policy's route
        s = int(next(s2 for p, s2, r, d in source_env.unwrapped.P[s][int(source.source_policy[s])]))
        path.append(s)
    wall = {path[3]}
    env = _frozenlake_with_wall(wall)
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    agent = SeapotAgent(source, config=SeapotConfig(), rng=np.random.default_rng(0), bus=bus, env=env)
    driver = Driver(env, agent, bus=bus, seed=0)
    results = [driver.run_episode() for _ in range(15)]
    assert [e.signal for e in rec.of("change_detected")][0] == "model"
    # Exploring beside the holes ends a few episodes in one; then the detour is known.
    assert all(r == 1.0 and done for r, _, done in results[-5:]), results
    assert results[-1][1] <= 14 + 4  # the source route was 14 steps; round the wall costs a few
    assert list(agent.actions) == [0, 1, 2, 3]  # no navigation subset outside voxelhome


def _sofa_run(share: bool, seed: int, episodes: int):
    env = gym.make("voxelhome/Household-v0")
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    for x in (0, 1, 2):  # the experiments' household target: a sofa across the living room
        env.unwrapped.world.place(x, 7, "sofa")
    agent = SeapotAgent(source, config=SeapotConfig(share_dynamics=share), rng=np.random.default_rng(seed), env=env)
    driver = Driver(env, agent, seed=seed)
    rewards = [driver.run_episode()[0] for _ in range(episodes)]
    return agent, rewards


def test_a_change_met_in_one_task_slice_is_known_in_the_others():
    # Pick-and-place has 20 task slices (item place x destination) over one house. Pooling
    # what is seen across them means the sofa is learned once, not once per slice.
    # Measured over these three seeds: about 15 changes met and 50 exploration steps a run
    # against 47 and 160 (the reward is close either way: -33.8 against -34.7).
    shared = [_sofa_run(True, seed, 30) for seed in range(3)]
    apart = [_sofa_run(False, seed, 30) for seed in range(3)]
    for what in ("changes_detected", "exploration_steps"):
        pooled, separate = (sum(getattr(a, what) for a, _ in runs) for runs in (shared, apart))
        assert pooled < 0.5 * separate, (what, pooled, separate)
    agent = shared[0][0]
    K = agent.slices.k
    assert K == 20
    # One detector per pose (the distance sensor cannot tell slices apart) ...
    assert all(0 <= key < agent.source.n_states // K for key in agent.monitor.detector.states())
    # ... a move seen in one slice is counted in all of them, and patches all of them ...
    seen = agent.model.experience.seen.total.reshape(-1, K, agent.source.n_actions)
    FORWARD, PICK_UP = 0, 3
    moved = seen[:, :, FORWARD]
    assert (moved == moved[:, :1]).all() and moved.sum() > 0
    patched = agent.model.patched.reshape(-1, K, agent.source.n_actions)[:, :, FORWARD]
    assert patched.any() and (patched == patched[:, :1]).all()
    # ... but picking up is pooled only where it is the same in every slice: where no item
    # can lie (-10 everywhere), not at the places where the item lies in some slices.
    pick = agent.slices.shared[:, PICK_UP]
    assert pick.any() and not pick.all()
    assert agent.slices.shared[:, FORWARD].all()
    # A change marks its pose in every slice.
    changed = np.fromiter(agent.changed, dtype=np.int64)
    poses, counts = np.unique(changed // K, return_counts=True)
    assert (counts == K).all()


def test_share_dynamics_off_keeps_slices_apart():
    agent, _ = _sofa_run(False, 0, 3)
    assert agent.slices.k == 1


def _frozenlake(desc, slippery):
    return gym.make("FrozenLake-v1", desc=desc, is_slippery=slippery)


LAKE_SOURCE = ["SFFF", "FHFH", "FFFH", "HFFG"]
LAKE_TARGET = ["SFFF", "FHFH", "FHFH", "FFFG"]  # a hole on the source's path; one hole gone


def _lake_success(slippery: bool, seed: int, config=SeapotConfig(), episodes: int = 50) -> float:
    source = SourceKnowledge.from_model(_frozenlake(LAKE_SOURCE, slippery), np.random.default_rng(0))
    env = _frozenlake(LAKE_TARGET, slippery)
    agent = SeapotAgent(source, config, rng=np.random.default_rng(seed), env=env)
    driver = Driver(env, agent, seed=seed)
    results = [driver.run_episode() for _ in range(episodes)]
    return float(np.mean([r > 0 for r, _, _ in results[10:]]))


def test_a_new_hole_is_a_hole_whichever_way_you_enter_it():
    # Entering the new hole is the same s -> s' as in the source: only the episode's end
    # changed. The target model learns it as a property of arriving there, for every pair.
    assert all(_lake_success(False, seed) == 1.0 for seed in range(3))
    # Slippery: the optimum succeeds 99% of the time, through where a hole was (a moved hole
    # leaves a gap). Without looking again at what the source ruled out next to the change, or
    # with one sample taken as the truth on that new ground (m_new = 1), 0.0-0.85.
    assert all(_lake_success(True, seed) >= 0.9 for seed in range(3))
    assert min(_lake_success(True, seed, SeapotConfig(m_new=1)) for seed in range(5)) < 0.9


def test_the_papers_variant_runs_as_the_paper_describes():
    config = SeapotConfig.paper()
    assert (config.composition, config.optimism, config.potential, config.signals) == \
        ("paper", "bound", "source_value", ("bocpd",))
    results, rec, agent = _run("voxelhome/HouseholdNav-v0", HOUSEHOLD_BLOCKED, "seapot", 0, episodes=4,
                               config=config)
    assert {e.signal for e in rec.of("change_detected")} <= {"bocpd", "active"}
    solved = rec.of("local_policy_solved")
    assert solved
    # Local policy inside the sub-space, source policy elsewhere.
    pi = agent.composed_policy()
    inside = set().union(*(r.policy for r in agent.regions))
    outside = np.setdiff1d(np.arange(pi.size), list(inside))
    assert (pi[outside] == agent.source_policy[outside]).all()
    assert all(pi[s] == a for r in agent.regions for s, a in r.policy.items() if not
               any(s in later.policy for later in agent.regions[r.id + 1:]))


def test_an_optimistic_pair_once_tried_is_planned_without_its_optimism():
    # Found re-measuring scenario 05 (seed 13): where the sensor saw the view open, R-MAX
    # valued a wall at the bound; after bumping it once that optimism was gone from the
    # values the agent acted on only if something else made it re-solve. It pushed into the
    # wall about 390 times, to the 1,000-step limit.
    from seapot.scenario import load_scenario

    scenario = load_scenario("scenarios/05_pick_and_place_moved_table.toml")
    session = start_run(dataclasses.replace(scenario, seed=13), run=0)
    steps = 0
    while True:
        session.step()
        steps += 1
        if session.driver.done:
            break
    assert steps < 600, steps


def test_a_written_off_end_is_looked_at_again_only_at_its_own_price():
    # The Malmo cliff walk: lava along the cliff was lava in the source too. Hoping a hole
    # next to a change is gone is worth a look (FrozenLake), but arriving in lava still costs
    # -100: the optimism is about what comes after arriving, not about the arrival. Before,
    # every run's first episode ended in the lava on purpose.
    from seapot.scenario import load_scenario

    scenario = load_scenario("scenarios/14_malmo_cliff_walking.toml")
    for run in range(2):
        session = start_run(scenario, run=run)
        rewards = []
        for _ in range(3):
            session.driver.reset()
            while not session.driver.done:
                session.step()
            rewards.append(session.driver.total_reward)
        assert min(rewards) > -100, rewards
