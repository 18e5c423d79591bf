"""Change detection on a vector sensor: one detector per pose and component, so a block that the
distance ahead never reads (beside the route) is still seen; the scalar path is unchanged."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("minigrid")

from seapot.driver import Driver  # noqa: E402
from seapot.envs.minigrid import make  # noqa: E402
from seapot.events import EventBus, EventRecorder  # noqa: E402
from seapot.registry import make_agent  # noqa: E402
from seapot.source import SourceKnowledge  # noqa: E402

SIDE = (2, 12)  # beside the start room's route (x = 3 north, then row 12 east), never ahead of it


def _sensor_changes(sensor: str, episodes: int = 3, seed: int = 0):
    source_env = make("MiniGrid-FourRooms-v0", sensor=sensor)
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    target = make("MiniGrid-FourRooms-v0", sensor=sensor, edits=[("wall", [SIDE])])
    bus, rec = EventBus(), EventRecorder(("change_detected",))
    bus.subscribe(rec)
    agent = make_agent("seapot", target, source=source, seed=seed, bus=bus)
    driver = Driver(target, agent, bus=bus, seed=seed)
    results = [driver.run_episode() for _ in range(episodes)]
    return [e for e in rec.of("change_detected") if e.signal == "bocpd"], results, agent, target


def test_the_block_is_off_the_route_and_out_of_the_distance_sensors_sight():
    env = make("MiniGrid-FourRooms-v0", sensor="distance")
    edited = make("MiniGrid-FourRooms-v0", sensor="distance", edits=[("wall", [SIDE])])
    route = [env.layout.state(3, y, 3) for y in range(12, 16)] + [env.layout.state(x, 12, 0) for x in range(3, 9)]
    assert np.array_equal(env.sensor_readings(route), edited.sensor_readings(route))


def test_a_block_beside_the_route_is_seen_by_the_side_rays_only():
    seen, results, _, _ = _sensor_changes("distance")
    assert seen == [] and all(s for _, _, s in results)
    seen, results, agent, target = _sensor_changes("rays")
    assert seen and all(s for _, _, s in results)
    assert agent.monitor.width == 3
    # The detection is at a pose next to the block.
    cells = target.state_cells(np.array([e.state for e in seen]))
    assert min(abs(int(x) - SIDE[0]) + abs(int(y) - SIDE[1]) for x, y in cells) <= 1


def test_a_vector_detector_keys_each_component():
    _, _, agent, _ = _sensor_changes("rays", episodes=1)
    keys = agent.monitor.detector.states()
    assert len(keys) and len(keys) % 3 == 0  # three detectors for each pose read
    poses = np.unique(keys // 3)
    assert np.array_equal(np.sort(keys), np.sort((poses[:, None] * 3 + np.arange(3)).ravel()))


def _returns(method: str, sensor: str, episodes: int = 6):
    from seapot.envs.minigrid_cases import build_case

    source_env, target = build_case("wall_opened", sensor=sensor)
    source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
    driver = Driver(target, make_agent(method, target, source=source, seed=0), seed=0)
    return [driver.run_episode()[0] for _ in range(episodes)]


def test_an_opened_doorway_is_seen_by_the_side_rays_and_taken():
    # The source went round (-10); the doorway (9, 12) is open in the target (optimum 6).
    # Walking north through the start room, a side ray looks along row 12 through the doorway;
    # the walls there are hoped open and tried (episodes -10, -4, -4, 4, then 6).
    assert 6.0 in _returns("seapot", "rays")
    assert max(_returns("seapot", "distance")) == -10.0  # the distance ahead never looks there
    assert max(_returns("no_subspace", "rays")) == -10.0  # nor does planning alone try it


def test_voxelhomes_viewpoint_as_the_sensor():
    import gymnasium as gym

    import voxelhome  # noqa: F401
    from seapot.envs.contract import contract
    from seapot.envs.viewpoint import ViewpointSensor

    env = ViewpointSensor(gym.make("voxelhome/HouseholdNav-v0"))
    c = contract(env)
    assert c.sensor.key == "sensor" and c.sensor.noise == 0.0
    rng = np.random.default_rng(0)
    for seed in range(20):  # each step's reading is the observation's viewpoint, flattened
        obs, info = env.reset(seed=seed)
        for _ in range(5):
            assert np.array_equal(info["sensor"], obs["viewpoint"].ravel())
            assert np.array_equal(c.sensor.readings([info["state"]])[0], info["sensor"])
            obs, _, terminated, truncated, info = env.step(int(rng.integers(3)))
            if terminated or truncated:
                break
    from voxelhome.blocks import BY_NAME

    fresh = ViewpointSensor(gym.make("voxelhome/HouseholdNav-v0"))
    poses = [fresh.unwrapped.encode(fresh.unwrapped.world.cell(2, 7), h, 0, 0) for h in range(4)]
    obstacle = BY_NAME["obstacle"].id
    assert not (contract(fresh).sensor.readings(poses) == obstacle).any()
    fresh.unwrapped.world.place(2, 8, "obstacle")  # the readings follow the world's edits
    assert (contract(fresh).sensor.readings(poses) == obstacle).any()
