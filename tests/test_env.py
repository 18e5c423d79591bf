"""The Gymnasium environments: API, determinism, slip, sensor, rewards, state index, model."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import voxelhome
from voxelhome import Actions, TaskError, VoxelHomeEnv
from voxelhome.tasks import INVALID_REWARD, STEP_REWARD, SUCCESS_REWARD
from voxelhome.world import HEADING_DX, HEADING_DY

FIXED_IDS = [i for i in voxelhome.REGISTERED if i != "voxelhome/House-v0"]


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_check_env(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_check_env_parametrised_house():
    env = gym.make("voxelhome/House-v0", house="taxi", task={"kind": "navigate", "goal": "red"})
    check_env(env.unwrapped)


@pytest.mark.parametrize(
    "env_id, n_states",
    [
        ("voxelhome/Taxi-v0", 2_000),
        ("voxelhome/Household-v0", 8_000),
        ("voxelhome/Minecraft-v0", 63_360),
        ("voxelhome/TaxiNav-v0", 100),
        ("voxelhome/HouseholdNav-v0", 400),
    ],
)
def test_state_counts(env_id, n_states):
    assert gym.make(env_id).unwrapped.n_states == n_states


def test_state_index_is_a_bijection():
    env = gym.make("voxelhome/Household-v0").unwrapped
    s = np.arange(env.n_states)
    cell, h, p, d = env.decode(s)
    assert np.array_equal(env.encode(cell, h, p, d), s)
    assert cell.max() == 99 and h.max() == 3 and p.max() == 4 and d.max() == 3


def test_moves_keep_the_task_slice_and_behave_alike_in_every_slice():
    # What `task_slices` promises agents that share dynamics across slices (SeapotConfig).
    env = gym.make("voxelhome/Household-v0").unwrapped
    env.world.place(1, 7, "sofa")
    K = env.task_slices
    assert K == env.n_p * env.n_d == 20
    t = env.transition_table()
    s = np.arange(env.n_states)
    for a in env.navigation_actions:
        nxt, prob = t.next_state[:, a], t.prob[:, a]
        assert ((nxt % K == (s % K)[:, None]) | (prob == 0)).all()
        pose_next = np.where(prob > 0, nxt // K, -1).reshape(-1, K, nxt.shape[1])  # (pose, slice, k)
        assert (pose_next == pose_next[:, :1]).all()
        probs = prob.reshape(-1, K, prob.shape[1])
        assert np.allclose(probs, probs[:, :1])
        assert np.allclose(t.reward[:, a][prob > 0], -1.0)


def _trajectory(env_id, seed, steps=300):
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [info["state"]]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(int(rng.integers(5)))
        out.append((info["state"], r, round(info["distance"], 9)))
        if term or trunc:
            obs, info = env.reset()
            out.append(info["state"])
    return out


def test_same_seed_same_trajectory():
    assert _trajectory("voxelhome/Minecraft-v0", 7) == _trajectory("voxelhome/Minecraft-v0", 7)
    assert _trajectory("voxelhome/Minecraft-v0", 7) != _trajectory("voxelhome/Minecraft-v0", 8)


def test_slip_frequencies():
    # An invalid pick up leaves the heading alone when it happens as intended; a slip turns.
    env = VoxelHomeEnv(house="household", task={"kind": "navigate", "goal": "study"}, max_steps=10**6)
    env.reset(seed=3)
    turns = {0: 0, -1: 0, 1: 0}
    n = 20_000
    for _ in range(n):
        before = env.heading
        _, reward, *_ = env.step(Actions.PICK_UP)
        delta = (env.heading - before + 1) % 4 - 1
        turns[delta] += 1
        assert reward == (INVALID_REWARD if delta == 0 else STEP_REWARD)
    assert abs(turns[0] / n - 0.8) < 0.015
    assert abs(turns[-1] / n - 0.1) < 0.015
    assert abs(turns[1] / n - 0.1) < 0.015


def _true_distance(world, x, y, h, cap):
    k = 0
    while not world.is_blocked(x + (k + 1) * HEADING_DX[h], y + (k + 1) * HEADING_DY[h]):
        k += 1
    return min(k + 0.5, cap)


def test_distance_equals_true_distance_without_noise():
    env = VoxelHomeEnv(house="minecraft", sensor_noise=0.0, slip=0.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        free = env.world.free_cells()
        x, y = free[rng.integers(len(free))]
        env.start = (int(x), int(y), int(rng.integers(4)))
        obs, info = env.reset(seed=int(rng.integers(1000)))
        want = _true_distance(env.world, int(x), int(y), env.heading, env.sensor_range)
        assert info["distance"] == want
        assert obs["distance"][0] == pytest.approx(want)


def test_distance_noise_has_the_configured_spread():
    env = VoxelHomeEnv(house="household", sensor_noise=0.3, slip=0.0, start=(5, 5, 0), max_steps=10**6)
    env.reset(seed=0)
    readings = [env.step(Actions.PICK_UP)[4]["distance"] for _ in range(5000)]
    true = _true_distance(env.world, 5, 5, 0, env.sensor_range)
    assert np.mean(readings) == pytest.approx(true, abs=0.02)
    assert np.std(readings) == pytest.approx(0.3, rel=0.05)


def test_distance_sees_a_dropped_obstacle():
    env = VoxelHomeEnv(house="household", sensor_noise=0.0, slip=0.0, start=(5, 9, 0))
    env.reset(seed=0)
    assert env.step(Actions.PICK_UP)[4]["distance"] == 4.5  # cells (5, 8)..(5, 5) free, wall at y=4
    env.world.place(5, 7)
    assert env.step(Actions.PICK_UP)[4]["distance"] == 1.5


def test_pick_and_place_rewards():
    env = VoxelHomeEnv(house="taxi", slip=0.0, start=(0, 0, 1), task={"kind": "pick_and_place", "source": "red", "destination": "green"})
    obs, info = env.reset(seed=0)
    assert env.item_cell() == (0, 0)
    assert env.step(Actions.PUT_DOWN)[1] == INVALID_REWARD  # nothing held
    obs, r, term, trunc, info = env.step(Actions.PICK_UP)
    assert r == STEP_REWARD and obs["inventory"].sum() == 1 and env.item_cell() is None
    assert env.step(Actions.PICK_UP)[1] == INVALID_REWARD  # already held
    assert env.step(Actions.PUT_DOWN)[1] == INVALID_REWARD  # not at the destination
    # Walk to green (4, 0): down, round the wall at x=2, up.
    path = [Actions.TURN_RIGHT, Actions.FORWARD, Actions.FORWARD, Actions.TURN_LEFT] + [Actions.FORWARD] * 4
    path += [Actions.TURN_LEFT, Actions.FORWARD, Actions.FORWARD]
    for a in path:
        assert env.step(a)[1] == STEP_REWARD
    assert (env.cell % 5, env.cell // 5) == (4, 0)
    obs, r, term, trunc, info = env.step(Actions.PUT_DOWN)
    assert (r, term, info.get("success")) == (SUCCESS_REWARD, True, True)


def test_navigation_success_reward():
    env = VoxelHomeEnv(house="taxi", slip=0.0, start=(4, 2, 2), task={"kind": "navigate", "goal": "blue"})
    env.reset(seed=0)
    assert env.step(Actions.FORWARD)[1] == STEP_REWARD
    obs, r, term, trunc, info = env.step(Actions.FORWARD)
    assert (r, term) == (SUCCESS_REWARD, True)


def test_truncation():
    env = VoxelHomeEnv(house="taxi", max_steps=5, start=(2, 2, 0))
    env.reset(seed=0)
    flags = [env.step(Actions.TURN_LEFT)[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_blocked_start_and_bad_options_raise():
    with pytest.raises(TaskError, match="blocked"):
        VoxelHomeEnv(house="taxi", start=(2, 0, 0)).reset(seed=0)
    with pytest.raises(TaskError, match="unknown goal landmark 'attic'"):
        VoxelHomeEnv(house="taxi", task={"kind": "navigate", "goal": "attic"})
    with pytest.raises(TaskError, match="slip"):
        VoxelHomeEnv(slip=1.5)
    with pytest.raises(ValueError, match="invalid action"):
        env = VoxelHomeEnv(house="taxi")
        env.reset(seed=0)
        env.step(7)


def test_mid_episode_edit_changes_dynamics():
    env = VoxelHomeEnv(house="household", slip=0.0, sensor_noise=0.0, start=(5, 9, 0))
    env.reset(seed=0)
    env.world.place(5, 8)
    before = env.cell
    env.step(Actions.FORWARD)
    assert env.cell == before  # the new obstacle stops it
    env.world.remove(5, 8)
    env.step(Actions.FORWARD)
    assert (env.cell % 10, env.cell // 10) == (5, 8)


@pytest.mark.parametrize("slip", [0.0, 0.2])
def test_transition_table_matches_step(slip):
    env = VoxelHomeEnv(house="taxi", slip=slip, sensor_noise=0.0)
    env.world.place(2, 2)
    env.world.set_block(1, 3, 0, "lava")  # a hazard: walking onto it ends the episode
    table = env.transition_table()
    np.testing.assert_allclose(table.prob.sum(axis=2), 1.0)
    rng = np.random.default_rng(1)
    env.reset(seed=1)
    counts: dict[tuple[int, int], dict[int, int]] = {}
    for _ in range(30_000):
        s = env.state
        a = int(rng.integers(5))
        _, r, term, trunc, info = env.step(a)
        counts.setdefault((s, a), {}).setdefault(info["state"] if not term else -1, 0)
        counts[(s, a)][info["state"] if not term else -1] += 1
        k = np.flatnonzero((table.next_state[s, a] == info["state"]) & (table.prob[s, a] > 0))
        assert k.size == 1, "every observed transition is in the table"
        assert table.reward[s, a, k[0]] == r and table.done[s, a, k[0]] == term
        if term or trunc:
            env.reset()
    if slip == 0.0:
        for (s, a), seen in counts.items():
            assert len(seen) == 1


def test_successors_and_state_cells():
    env = VoxelHomeEnv(house="taxi", task={"kind": "navigate", "goal": "blue"}, slip=0.2)
    s = env.encode(env._cell_index(0, 1), 2, 0, 0)  # (0, 1) facing south
    succ = env.successors(s)
    assert len(succ) == 5
    assert set(env.state_cells(succ[0]).tolist()[i][1] for i in range(len(succ[0]))) == {1, 2}
    assert env.goal_cell(s) == (4, 4)


def test_render_modes():
    env = gym.make("voxelhome/Household-v0", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (160, 160, 3) and img.dtype == np.uint8
    env = gym.make("voxelhome/Household-v0", render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert len(text.splitlines()) == 10 and any(ch in text for ch in "^>v<")


def test_move_item_changes_the_task_not_the_house():
    env = gym.make("voxelhome/Household-v0").unwrapped
    env.reset(seed=0)
    revision = env.world.revision
    place = next(p for p in env.places if p != env.places[env.p])
    assert env.move_item(place) and env.places[env.p] == place
    assert env.state == env.encode(env.cell, env.heading, env.p, env.d)
    assert not env.move_item(place)  # already there
    other = next(p for p in env.places if p != place)
    assert not env.move_item(other, now=False) and env.places[env.p] == place  # later episodes only
    env.reset(seed=1)
    assert env.places[env.p] == other
    assert env.world.revision == revision
    with pytest.raises(TaskError, match="not a place"):
        env.move_item("garage")
    nav = gym.make("voxelhome/HouseholdNav-v0").unwrapped
    with pytest.raises(TaskError, match="no item"):
        nav.move_item("kitchen")


def test_lava_ends_the_episode_and_the_exact_source_walks_round_it():
    from seapot.source import SourceKnowledge

    kw = dict(house="household", task={"kind": "navigate", "goal": "study"}, start=(2, 7, 1), slip=0.0)
    env = gym.make("voxelhome/House-v0", **kw).unwrapped
    revision = env.world.layout_revision
    env.world.set_block(3, 7, 0, "lava")  # the cell east of the start
    assert env.world.is_hazard(3, 7) and not env.world.is_blocked(3, 7)
    assert env.world.layout_revision == revision + 1  # the dynamics changed
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(Actions.FORWARD)
    assert terminated and reward == env.hazard_reward == -100.0 and info["hazard"] and "success" not in info
    t = env.transition_table()
    s = env.encode(7 * 10 + 2, 1, 0, 0)
    assert t.done[s, Actions.FORWARD, 0] and t.reward[s, Actions.FORWARD, 0] == -100.0
    policy = SourceKnowledge.from_model(env, np.random.default_rng(0)).source_policy
    _, info = env.reset(seed=0)
    for _ in range(60):
        _, _, terminated, _, info = env.step(int(policy[info["state"]]))
        if terminated:
            break
    assert info.get("success"), "the source policy reaches the study without stepping on the lava"
    env.start = (3, 7, 1)
    with pytest.raises(TaskError, match="hazard"):
        env.reset(seed=0)


def test_an_episode_that_ends_in_lava_is_not_a_success():
    from seapot.driver import Driver
    from seapot.events import EventBus, EventRecorder

    class Forward:
        name, mode = "forward", "source"

        def begin_episode(self, *args):
            pass

        def act(self, state):
            return 0

        def observe(self, *args):
            pass

    env = gym.make("voxelhome/House-v0", house="household", task={"kind": "navigate", "goal": "study"},
                   start=(2, 7, 1), slip=0.0)
    env.unwrapped.world.set_block(3, 7, 0, "lava")  # the cell east of the start
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    reward, steps, success = Driver(env, Forward(), bus=bus, seed=0).run_episode()
    assert (reward, steps, success) == (-100.0, 1, False)
    assert rec.of("episode_end")[0].success is False


@pytest.mark.parametrize("env_id", FIXED_IDS)
def test_step_tables_are_what_step_does_in_every_state(env_id):
    env = gym.make(env_id, slip=0.0, sensor_noise=0.0).unwrapped
    env.world.set_block(1, 3, 0, "lava") if env_id.endswith("Taxi-v0") else None  # a hazard too
    env.reset(seed=0)
    nxt, reward, ends = env.step_tables()
    rng = np.random.default_rng(3)
    states = rng.choice(env.n_states, size=min(env.n_states, 1500), replace=False)
    for s in states:
        cell, heading, p, d = (int(v) for v in env.decode(int(s)))
        if not env.world.is_blocked(*env.world.xy(cell)) and cell != env._goal_cells[d]:
            for a in range(len(Actions)):
                env.cell, env.heading, env.p, env.d, env.steps = cell, heading, p, d, 0
                _, r, term, _, info = env.step(a)
                assert (info["state"], r, term) == (nxt[s, a], reward[s, a], ends[s, a]), (int(s), a)


def test_advance_is_what_steps_leave_behind():
    env = VoxelHomeEnv(house="household", slip=0.2, sensor_noise=0.1)
    twin = VoxelHomeEnv(house="household", slip=0.2, sensor_noise=0.1)
    for e in (env, twin):
        e.reset(seed=5)
        e.step(1)  # both draw their first block of slips
    nxt, _, ends = twin.step_tables()
    slips, noise = twin.random_ahead()
    assert slips.size == 4095 and noise.size == 4094
    s, actions = twin.state, (0, 2, 0, 1, 0, 0, 3, 0, 0, 2)
    for i, a in enumerate(actions):  # what compiled code does with the tables and the draws
        act = a if slips[i] >= 0.2 else (1 if slips[i] < 0.1 else 2)
        assert not ends[s, act]
        s = nxt[s, act]
        _, _, term, _, info = env.step(a)
        assert s == info["state"] and not term
    twin.advance(s, len(actions), len(actions), len(actions))
    assert (twin.state, twin.steps, twin._ui, twin._ni) == (env.state, env.steps, env._ui, env._ni)
    assert twin.world.agent_cell == env.world.agent_cell
    ours, theirs = twin.step(0), env.step(0)  # and the next step draws the same numbers
    assert ours[1:4] == theirs[1:4] and ours[4] == theirs[4]
