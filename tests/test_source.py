"""Source knowledge: what it records, an exact save/load round trip, clear errors on bad files."""

from __future__ import annotations

import json
import zipfile

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401  (registers the environments)
from seapot import cli
from seapot.envs.contract import make_adapter
from seapot.exceptions import ArtifactError
from seapot.mdp import TabularMDP
from seapot.rmax import RMaxAgent, RMaxConfig
from seapot.source import VERSION, SensorHistory, SourceKnowledge, learn_source
from voxelhome.tasks import STEP_REWARD, SUCCESS_REWARD


@pytest.fixture(scope="module")
def taxi_knowledge():
    env = gym.make("voxelhome/Taxi-v0")
    return learn_source(env, make_adapter(env), 20, np.random.default_rng(0), RMaxConfig(),
                        {"env_id": "voxelhome/Taxi-v0", "seed": 0})


def test_knowledge_matches_the_true_model(taxi_knowledge):
    k = taxi_knowledge
    env = gym.make("voxelhome/Taxi-v0")
    table = env.unwrapped.transition_table()
    tried = k.tried()
    assert 1000 < tried.sum() < tried.size
    for s, a in np.argwhere(tried)[:: max(1, int(tried.sum()) // 300)]:
        true_next = set(table.next_state[s, a][table.prob[s, a] > 0].tolist())
        assert set(k.reachable(s, a).tolist()) <= true_next  # only what can happen is recorded
        assert np.all(k.reach_counts(s, a) > 0)
    s = int(np.argwhere(tried.all(axis=1))[0, 0])
    assert set(k.adjacent(s).tolist()) == set(np.concatenate([k.reachable(s, a) for a in range(5)]).tolist())
    assert k.metadata["episodes"] == 20 and k.metadata["m"] == 1


def test_sensor_history_is_per_state_in_time_order():
    h = SensorHistory(4)
    for t, s in enumerate([2, 0, 2, 3, 2]):
        h.add(s, np.array([float(t), -float(t)]))
    ptr, values = h.ragged()
    assert list(ptr) == [0, 1, 1, 4, 5]
    assert values[ptr[2]:ptr[3], 0].tolist() == [0.0, 2.0, 4.0]
    assert values.shape == (5, 2)


def test_sensor_history_of_voxelhome_is_the_distance(taxi_knowledge):
    k = taxi_knowledge
    assert k.sensor_values.shape[1] == 1
    visits = np.diff(k.sensor_ptr)
    s = int(visits.argmax())
    readings = k.sensor_history(s)[:, 0]
    assert readings.size == visits.max() > 5 and np.all(readings >= 0)


def test_round_trip_is_exact(taxi_knowledge, tmp_path):
    path = tmp_path / "taxi.npz"
    taxi_knowledge.save(path)
    back = SourceKnowledge.load(path)
    for name in ("source_policy", "value", "q", "reach_ptr", "reach_next", "reach_count",
                 "reach_reward", "reach_done", "sensor_ptr", "sensor_values"):
        a, b = getattr(taxi_knowledge, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert back.reach_reward.dtype == np.float64 and back.reach_done.dtype == bool
    assert back.reach_done.any() and not back.reach_done.all()
    assert back.metadata == taxi_knowledge.metadata


def test_bad_files_fail_clearly(taxi_knowledge, tmp_path):
    text = tmp_path / "notes.npz"
    text.write_text("not an archive")
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.zeros(3))
    with pytest.raises(ArtifactError, match="not a seapot source-knowledge file"):
        SourceKnowledge.load(text)
    with pytest.raises(ArtifactError, match="not seapot source knowledge"):
        SourceKnowledge.load(foreign)
    with pytest.raises(ArtifactError, match="no such file"):
        SourceKnowledge.load(tmp_path / "missing.npz")

    good = tmp_path / "good.npz"
    taxi_knowledge.save(good)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(ArtifactError):
        SourceKnowledge.load(truncated)

    newer = tmp_path / "newer.npz"
    with np.load(good) as data:
        arrays = {n: data[n] for n in data.files}
    arrays["header"] = np.array(str(arrays["header"]).replace(f'"version": {VERSION}',
                                                              '"version": 99'))
    np.savez(newer, **arrays)
    with pytest.raises(ArtifactError, match="version 99"):
        SourceKnowledge.load(newer)

    broken = tmp_path / "broken.npz"
    arrays = {n: data for n, data in np.load(good).items()}
    arrays["reach_ptr"] = arrays["reach_ptr"][:-5]
    np.savez(broken, **arrays)
    with pytest.raises(ArtifactError, match="corrupt"):
        SourceKnowledge.load(broken)
    misaligned = tmp_path / "misaligned.npz"
    arrays = {n: data for n, data in np.load(good).items()}
    arrays["reach_done"] = arrays["reach_done"][:-1]
    np.savez(misaligned, **arrays)
    with pytest.raises(ArtifactError, match="corrupt"):
        SourceKnowledge.load(misaligned)
    assert zipfile.is_zipfile(good)


def test_cli_learn_source(tmp_path, capsys):
    out = tmp_path / "fl.npz"
    rc = cli.main(["learn-source", "--env", "FrozenLake-v1", "--episodes", "30", "--seed", "2",
                   "--out", str(out), "--env-kwargs", '{"is_slippery": false}', "--no-progress"])
    assert rc == 0
    k = SourceKnowledge.load(out)
    assert k.n_states == 16 and k.sensor_values.shape[1] == 0
    assert k.metadata["env_kwargs"] == {"is_slippery": False} and k.metadata["seed"] == 2
    assert cli.main(["learn-source", "--env", "NoSuchEnv-v0", "--episodes", "1",
                     "--out", str(out)]) == 2
    assert "NoSuchEnv" in capsys.readouterr().err


def test_version_1_file_says_to_re_create_it(taxi_knowledge, tmp_path):
    """A file from before rewards and episode ends were kept: by hand, as version 1 wrote it."""
    old = tmp_path / "old.npz"
    k = taxi_knowledge
    header = {"format": "seapot.source-knowledge", "version": 1, "metadata": k.metadata}
    v1 = ("source_policy", "value", "q", "reach_ptr", "reach_next", "reach_count",
          "sensor_ptr", "sensor_values")
    with open(old, "wb") as f:
        np.savez_compressed(f, header=np.array(json.dumps(header, sort_keys=True)),
                            **{n: getattr(k, n) for n in v1})
    with pytest.raises(ArtifactError) as err:
        SourceKnowledge.load(old)
    msg = str(err.value)
    assert str(old) in msg and "version 1" in msg and f"version {VERSION}" in msg
    assert "seapot learn-source" in msg and "SourceKnowledge.from_model" in msg


def _entry_pairs(k: SourceKnowledge) -> tuple[np.ndarray, np.ndarray]:
    """(state, action) of every CSR entry."""
    pair = np.repeat(np.arange(k.n_states * k.n_actions), np.diff(k.reach_ptr))
    return pair // k.n_actions, pair % k.n_actions


def _assert_sorted_outcomes(k: SourceKnowledge) -> None:
    pair = np.repeat(np.arange(k.n_states * k.n_actions), np.diff(k.reach_ptr))
    key = (pair * k.n_states + k.reach_next) * 2 + k.reach_done
    assert np.all(np.diff(key) > 0)  # sorted by (pair, next, done), no duplicate outcome


def _assert_matches_model(k: SourceKnowledge, mdp: TabularMDP, pairs) -> None:
    """Each entry is the probability-weighted merge of the model's equal outcomes."""
    for s, a in pairs:
        want: dict[tuple[int, bool], list[float]] = {}
        for s2, p, r, d in zip(mdp.next_state[s, a], mdp.prob[s, a], mdp.reward[s, a],
                               mdp.done[s, a]):
            if p > 0:
                acc = want.setdefault((int(s2), bool(d)), [0.0, 0.0])
                acc[0] += p
                acc[1] += p * r
        got = {(int(s2), bool(d)): float(r) for s2, d, r in
               zip(k.reachable(s, a), k.reach_dones(s, a), k.reach_rewards(s, a))}
        assert got.keys() == want.keys(), (s, a)
        for key, (p, pr) in want.items():
            assert got[key] == pytest.approx(pr / p), (s, a, key)


def test_from_model_household_nav_ends_only_into_the_goal():
    env = gym.make("voxelhome/HouseholdNav-v0")
    u = env.unwrapped
    k = SourceKnowledge.from_model(env, np.random.default_rng(0))
    _assert_sorted_outcomes(k)
    s, a = _entry_pairs(k)
    gx, gy = u.world.landmarks["study"][:2]

    def ends(states: np.ndarray) -> np.ndarray:
        cells = u.state_cells(states)
        return (((cells[:, 0] == gx) & (cells[:, 1] == gy))
                | u.world.hazard[cells[:, 0], cells[:, 1]])

    into_goal = ends(k.reach_next)
    assert into_goal.any() and np.array_equal(k.reach_done, into_goal)
    # Stepping into the goal pays SUCCESS_REWARD; the goal itself is absorbing and pays 0.
    arrive = k.reach_done & ~ends(s)
    assert arrive.any() and np.all(k.reach_reward[arrive] == SUCCESS_REWARD)
    assert np.all(k.reach_reward[k.reach_done & ends(s)] == 0.0)
    # Anything else is a step (-1) or an invalid pick/drop (-10), never a success.
    assert np.all(np.isin(k.reach_reward[~k.reach_done], [STEP_REWARD, -10.0]))
    assert np.all(k.reach_reward[~k.reach_done & (a < 3)] == STEP_REWARD)
    mdp = TabularMDP.from_transition_table(u.transition_table())
    _assert_matches_model(k, mdp, sorted(set(zip(s[arrive].tolist(), a[arrive].tolist())))
                          + [(int(x), int(y)) for x, y in zip(s[::97], a[::97])])


def test_from_model_frozen_lake_ends_in_holes_and_the_goal():
    env = gym.make("FrozenLake-v1", is_slippery=False, map_name="4x4")
    k = SourceKnowledge.from_model(env, np.random.default_rng(0))
    _assert_sorted_outcomes(k)
    assert np.all(np.diff(k.reach_ptr) == 1)  # deterministic: one outcome per pair
    letters = env.unwrapped.desc.ravel()
    s, _ = _entry_pairs(k)
    nxt = letters[k.reach_next]
    assert np.array_equal(k.reach_done, np.isin(nxt, [b"H", b"G"]))
    ended = np.isin(letters[s], [b"H", b"G"])
    assert (k.reach_done & ~ended).sum() >= 5  # every hole and the goal entered from outside
    pays = (nxt == b"G") & (letters[s] != b"G")  # the goal's own absorbing step pays 0
    assert pays.any() and np.array_equal(k.reach_reward, np.where(pays, 1.0, 0.0))
    _assert_matches_model(k, TabularMDP.from_gymnasium_env(env), np.argwhere(k.tried()))


class _Recorded(gym.Wrapper):
    """Noisy rewards, so a mean is a mean, and every transition as the agent saw it."""

    def __init__(self, env: gym.Env, seed: int) -> None:
        super().__init__(env)
        self.noise = np.random.default_rng(seed)
        self.seen: list[tuple[int, int, float, int, bool]] = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.obs = int(obs)
        return obs, info

    def step(self, action):
        obs, r, terminated, truncated, info = self.env.step(action)
        r = float(r) + float(self.noise.normal())
        self.seen.append((self.obs, int(action), r, int(obs), bool(terminated)))
        self.obs = int(obs)
        return obs, r, terminated, truncated, info


def test_from_agent_mean_rewards_are_what_was_observed():
    env = _Recorded(gym.make("FrozenLake-v1", is_slippery=True, map_name="4x4"), seed=5)
    k = learn_source(env, make_adapter(env), 40, np.random.default_rng(3), RMaxConfig())
    _assert_sorted_outcomes(k)
    seen: dict[tuple[int, int, int, bool], list[float]] = {}
    for s, a, r, s2, d in env.seen:
        seen.setdefault((s, a, s2, d), []).append(r)
    s, a = _entry_pairs(k)
    got = {(int(x), int(y), int(z), bool(d)): (int(c), float(r)) for x, y, z, d, c, r in
           zip(s, a, k.reach_next, k.reach_done, k.reach_count, k.reach_reward)}
    assert got.keys() == seen.keys()
    assert any(len(rs) > 1 for rs in seen.values())
    for key, rs in seen.items():
        assert got[key][0] == len(rs) and got[key][1] == pytest.approx(np.mean(rs)), key
    letters = env.unwrapped.desc.ravel()
    assert np.array_equal(k.reach_done, np.isin(letters[k.reach_next], [b"H", b"G"]))


def test_from_agent_keeps_an_ending_and_a_going_on_outcome_apart():
    agent = RMaxAgent(3, 2, RMaxConfig())
    for r, d in ((1.0, False), (3.0, True), (2.0, False)):
        agent.observe(0, 1, r, 2, d)
    agent.observe(2, 0, -1.0, 0, False)
    k = SourceKnowledge.from_agent(agent, SensorHistory(3), {})
    assert k.reachable(0, 1).tolist() == [2, 2]
    assert k.reach_dones(0, 1).tolist() == [False, True]
    assert k.reach_counts(0, 1).tolist() == [2, 1]
    assert k.reach_rewards(0, 1).tolist() == [1.5, 3.0]
    assert k.reachable(0, 0).size == k.reach_rewards(0, 0).size == k.reach_dones(0, 0).size == 0
    assert k.adjacent(0).tolist() == [2]
    assert k.reach_rewards(2, 0).tolist() == [-1.0] and k.reach_dones(2, 0).tolist() == [False]


def test_a_save_killed_mid_write_leaves_the_old_file_whole(taxi_knowledge, tmp_path, monkeypatch):
    import seapot.source as source_module

    path = tmp_path / "k.npz"
    taxi_knowledge.save(path)
    before = path.read_bytes()

    def cut(f, **arrays):
        f.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt  # killed in the middle of the write

    monkeypatch.setattr(source_module.np, "savez_compressed", cut)
    with pytest.raises(KeyboardInterrupt):
        taxi_knowledge.save(path)
    assert path.read_bytes() == before  # was: cut to the half-written bytes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.npz"]  # no temporary left behind
