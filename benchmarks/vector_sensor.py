"""What a vector sensor adds to change detection, and what it costs per step (issue 23, item 5).

Case: MiniGrid FourRooms (layout seed 0, seapot.envs.minigrid_cases), with a wall block set
beside the source route in the start room, off the route: the distance straight ahead never
looks at it; the rays (ahead, left, right) and the 7x7 view do. For each sensor, SEAPoT
runs 5 episodes at seeds 0-4 and we count the runs whose sensor detector (signal "bocpd")
fired, the step of the run at which it first did, and the mean return (the change does not
touch the route, so detecting it costs exploration and buys nothing here). A second case
puts the block on the route (the shut doorway), where every sensor should see it.

"count" rows: the alternative design, one detector per pose fed the count of components that
differ from the source's mean reading there (`CountMonitor`, here only), against one detector
per component (what `seapot.change.ChangeMonitor` does).

Cost: `ChangeMonitor.watch` per call, the same 20,000 (state, reading) pairs along the route
for each sensor, in microseconds, and the ratio against the scalar distance sensor measured
in the same run.

    .venv/bin/python benchmarks/vector_sensor.py
"""

from __future__ import annotations

import time

import numpy as np

from seapot.change import ChangeMonitor
from seapot.driver import Driver
from seapot.envs.minigrid import make
from seapot.events import EventBus
from seapot.experience import TaskSlices
from seapot.registry import make_agent
from seapot.source import SourceKnowledge
from seapot.transfer import SeapotConfig, _detector_settings

FOUR_ROOMS = "MiniGrid-FourRooms-v0"
SIDE = (2, 12)  # what `side_cell` finds on the route (checked in `main`)
SENSORS = ("distance", "rays", "view")
SEEDS = range(5)
EPISODES = 5


def route(env, source) -> list[int]:
    """States the source policy visits from the start in `env`'s layout."""
    from seapot.envs.contract import contract

    mdp = contract(env).model()
    _, info = env.reset(seed=0)
    s, out = int(info["state"]), []
    for _ in range(200):
        out.append(s)
        a = int(source.source_policy[s])
        if mdp.done[s, a, 0]:
            break
        s = int(mdp.next_state[s, a, 0])
    return out


def side_cell(states: list[int]) -> tuple[int, int]:
    """A free cell beside the route (4-adjacent to one of its cells, on none of them) that the
    distance ahead never reads from the route, while the rays do: blocking it changes no
    distance reading along the route and some ray reading."""
    distance, rays = make(FOUR_ROOMS, sensor="distance"), make(FOUR_ROOMS, sensor="rays")
    cells = {tuple(map(int, c)) for c in distance.state_cells(np.array(states))}
    for x, y in sorted(cells):
        for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            c = (x + dx, y + dy)
            if c in cells or not distance.layout.ground[c]:
                continue
            before = [e.sensor_readings(states) for e in (distance, rays)]
            after = [make(FOUR_ROOMS, sensor=e.sensor, edits=[("wall", [c])]).sensor_readings(states)
                     for e in (distance, rays)]
            if np.array_equal(before[0], after[0]) and not np.array_equal(before[1], after[1]):
                return c
    raise RuntimeError("no cell beside the route that only the side rays see")


class CountMonitor(ChangeMonitor):
    """The alternative measured against one detector per component: one detector per pose fed
    a summary, the count of components that differ from the source's mean reading there (by
    more than 3 source standard deviations, at least 0.5)."""

    def __init__(self, *args) -> None:
        super().__init__(*args)
        self._reference: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # pose -> source mean, tolerance

    def _watch_vector(self, state: int, features: np.ndarray) -> bool:
        pose = state // self.slices.k
        x = np.asarray(features, dtype=np.float64)
        if pose not in self.detector:
            history = self.source.sensor_history(state)
            if len(history):
                mean, tol = history.mean(axis=0), np.maximum(3.0 * history.std(axis=0), 0.5)
                self.detector.prime(pose, (np.abs(history - mean) > tol).sum(axis=1))
                self._reference[pose] = mean, tol
        ref = self._reference.get(pose)
        count = float((np.abs(x - ref[0]) > ref[1]).sum()) if ref is not None else 0.0
        reading = self.detector.update(pose, count)
        self.last_probability[int(state)] = float(reading.probability)
        self._before = self.recent.get(pose, x)
        self.recent[pose] = 0.8 * self._before + 0.2 * x
        return bool(reading.detected)


def _count_monitor(agent):
    """Swap the agent's change monitor for a `CountMonitor` with the same settings."""
    old = agent.monitor
    agent.monitor = CountMonitor(agent.source, agent.slices, old.signals, old.detector.settings)
    return agent


class FirstSeen:
    """An event listener: counts the run's steps and notes the step of each sensor detection."""

    def __init__(self) -> None:
        self.t, self.seen = 0, []

    def __call__(self, event) -> None:
        if event.kind == "step":
            self.t += 1
        elif event.kind == "change_detected" and event.signal == "bocpd":
            self.seen.append(self.t)


def run_seeds(source, make_target, count: bool = False) -> tuple[int, list[int], float]:
    """(runs whose sensor detector fired, first firing step of each, mean return) of SEAPoT
    (with `count`, its monitor swapped for a `CountMonitor`)."""
    fired, first, returns = 0, [], []
    for seed in SEEDS:
        target, bus, watcher = make_target(), EventBus(), FirstSeen()
        bus.subscribe(watcher)
        agent = make_agent("seapot", target, source=source, seed=seed, bus=bus)
        if count:
            _count_monitor(agent)
        driver = Driver(target, agent, bus=bus, seed=seed)
        returns += [driver.run_episode()[0] for _ in range(EPISODES)]
        if watcher.seen:
            fired += 1
            first.append(watcher.seen[0])
    return fired, first, float(np.mean(returns))


def detections(sensor: str, edit: tuple[int, int], count: bool = False) -> tuple[int, list[int], float]:
    """`run_seeds` on FourRooms with a wall block at `edit`."""
    source = SourceKnowledge.from_model(make(FOUR_ROOMS, sensor=sensor), np.random.default_rng(0))
    return run_seeds(source, lambda: make(FOUR_ROOMS, sensor=sensor, edits=[("wall", [edit])]), count)


def watch_cost(sensor: str, states: list[int], calls: int = 20_000, count: bool = False) -> float:
    """Microseconds per `ChangeMonitor.watch` over the route's states (source readings)."""
    env = make(FOUR_ROOMS, sensor=sensor)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    kind = CountMonitor if count else ChangeMonitor
    monitor = kind(source, TaskSlices(source, 1), ("bocpd",), _detector_settings(SeapotConfig(), env))
    seq = np.resize(np.asarray(states), calls)
    feats = env.sensor_readings(seq)
    for s, f in zip(seq[:500], feats[:500]):  # compile and prime outside the timing
        monitor.watch(int(s), f)
    t = time.perf_counter()
    for s, f in zip(seq, feats):
        monitor.watch(int(s), f)
    return (time.perf_counter() - t) / calls * 1e6


def main_opened() -> None:
    """The wall_opened case (docs/results/minigrid.md) under both designs: returns of 10 episodes."""
    from seapot.envs.minigrid_cases import build_case

    print("\nwall_opened (rays), seed 0, returns of 10 episodes:")
    for count in (False, True):
        source_env, target = build_case("wall_opened")
        source = SourceKnowledge.from_model(source_env, np.random.default_rng(0))
        agent = make_agent("seapot", target, source=source, seed=0)
        if count:
            _count_monitor(agent)
        driver = Driver(target, agent, seed=0)
        print(f"  {'count' if count else 'per component':14}", [driver.run_episode()[0] for _ in range(10)])


def main_noise() -> None:
    """Per component against the count, on noisy readings: alarms in the unchanged layout, and
    the side block."""
    print(f"\nnoisy readings (Gaussian sensor_noise), FourRooms: runs of {len(SEEDS)} with a sensor "
          "detection (first step), mean return")
    print(f"{'noise':>5} {'sensor':12} {'unchanged layout':>22} {'side block':>22}")
    for noise in (0.1, 0.3):
        for sensor in SENSORS[1:]:
            source = SourceKnowledge.from_model(make(FOUR_ROOMS, sensor=sensor, sensor_noise=noise),
                                                np.random.default_rng(0))
            for count in (False, True):
                cells = []
                for edits in ((), [("wall", [SIDE])]):
                    fired, first, ret = run_seeds(
                        source, lambda e=edits, s=sensor, n=noise: make(FOUR_ROOMS, sensor=s, sensor_noise=n, edits=e),
                        count)
                    step = f"{int(np.median(first))}" if first else "-"
                    cells.append(f"{fired}/{len(SEEDS)} ({step}) {ret:6.1f}")
                name = f"{sensor}, count" if count else sensor
                print(f"{noise:>5} {name:12} {cells[0]:>22} {cells[1]:>22}")


# ---- voxelhome: the distance against the viewpoint (3 x 3 blocks ahead) ------------------------
HOUSE = dict(house="household", task={"kind": "navigate", "goal": "study"}, start=(2, 7, 1))


def house(view: bool, block: tuple[int, int] | None = None):
    import gymnasium as gym

    import voxelhome  # noqa: F401
    from seapot.envs.viewpoint import ViewpointSensor

    env = gym.make("voxelhome/House-v0", **HOUSE)
    if block is not None:
        env.unwrapped.world.place(*block, "obstacle")
    return ViewpointSensor(env) if view else env


def house_route(env, source) -> list[int]:
    """The source policy's likeliest states from the fixed start (slip aside)."""
    from seapot.envs.contract import contract

    mdp = contract(env).model()
    _, info = env.reset(seed=0)
    s, out = int(info["state"]), []
    for _ in range(200):
        out.append(s)
        a = int(source.source_policy[s])
        k = int(np.argmax(mdp.prob[s, a]))
        if mdp.done[s, a, k]:
            break
        s = int(mdp.next_state[s, a, k])
    return out


def house_side_cell(states: list[int]) -> tuple[int, int]:
    """A free cell beside the route that the distance never reads from it and the view does."""
    from seapot.envs.contract import contract

    dist, view = house(False), house(True)
    cells = {tuple(map(int, c)) for c in dist.unwrapped.state_cells(np.array(states))}
    before = [contract(e).sensor.readings(np.array(states)) for e in (dist, view)]
    for x, y in sorted(cells):
        for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            c = (x + dx, y + dy)
            if c in cells or dist.unwrapped.world.is_blocked(*c) or c in dist.unwrapped.world.landmarks.values():
                continue
            after = [contract(house(v, c)).sensor.readings(np.array(states)) for v in (False, True)]
            if np.array_equal(before[0], after[0]) and not np.array_equal(before[1], after[1]):
                return c
    raise RuntimeError("no cell beside the route that only the view sees")


def house_detections(view: bool, block: tuple[int, int]) -> tuple[int, list[int], float]:
    """`run_seeds` on the household with an obstacle at `block`."""
    source = SourceKnowledge.from_model(house(view), np.random.default_rng(0))
    return run_seeds(source, lambda: house(view, block))


def house_watch_cost(view: bool, states: list[int], calls: int = 20_000) -> float:
    from seapot.envs.contract import contract

    env = house(view)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    monitor = ChangeMonitor(source, TaskSlices(source, 1), ("bocpd",), _detector_settings(SeapotConfig(), env))
    seq = np.resize(np.asarray(states), calls)
    feats = contract(env).sensor.readings(seq)
    for s, f in zip(seq[:500], feats[:500]):
        monitor.watch(int(s), f)
    t = time.perf_counter()
    for s, f in zip(seq, feats):
        monitor.watch(int(s), f)
    return (time.perf_counter() - t) / calls * 1e6


def main_house() -> None:
    env = house(False)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    states = house_route(env, source)
    side = house_side_cell(states)
    print(f"\nvoxelhome household, navigate to the study from (2, 7, east), slip 0.2: route of "
          f"{len(states)} states; obstacle beside it at {side}; the doorway (4, 6) shut for comparison")
    print(f"{'sensor':9} {'F':>3} {'side: fired':>12} {'first step':>11} {'mean return':>12} "
          f"{'doorway: fired':>15} {'first step':>11} {'mean return':>12} {'watch us':>9} {'x scalar':>9}")
    base = None
    for view in (False, True):
        f_side, first_side, ret_side = house_detections(view, side)
        f_door, first_door, ret_door = house_detections(view, (4, 6))
        cost = house_watch_cost(view, states)
        base = cost if base is None else base
        width = 9 if view else 1
        med = lambda xs: f"{int(np.median(xs))}" if xs else "-"  # noqa: E731
        print(f"{'viewpoint' if view else 'distance':9} {width:>3} {f_side:>9}/{len(SEEDS)} {med(first_side):>11} "
              f"{ret_side:>12.1f} {f_door:>12}/{len(SEEDS)} {med(first_door):>11} {ret_door:>12.1f} "
              f"{cost:>9.2f} {cost / base:>9.2f}")


def main() -> None:
    env = make(FOUR_ROOMS)
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    states = route(env, source)
    side = side_cell(states)
    assert side == SIDE, side
    print(f"FourRooms seed 0: route of {len(states)} states; block beside it at {side}; "
          f"{len(SEEDS)} seeds x {EPISODES} episodes of seapot")
    print(f"{'sensor':12} {'F':>3} {'side: fired':>12} {'first step':>11} {'mean return':>12} "
          f"{'doorway: fired':>15} {'first step':>11} {'watch us':>9} {'x scalar':>9}")
    base = None
    rows = [(sensor, False) for sensor in SENSORS] + [(sensor, True) for sensor in SENSORS[1:]]
    for sensor, count in rows:
        f_side, first_side, ret_side = detections(sensor, side, count)
        f_door, first_door, _ = detections(sensor, (9, 12), count)
        cost = watch_cost(sensor, states, count=count)
        base = cost if base is None else base
        width = make(FOUR_ROOMS, sensor=sensor).sensor_readings([0]).shape[1]
        med = lambda xs: f"{int(np.median(xs))}" if xs else "-"  # noqa: E731
        name = f"{sensor}, count" if count else sensor
        print(f"{name:12} {width:>3} {f_side:>9}/{len(SEEDS)} {med(first_side):>11} {ret_side:>12.1f} "
              f"{f_door:>12}/{len(SEEDS)} {med(first_door):>11} {cost:>9.2f} {cost / base:>9.2f}")


if __name__ == "__main__":
    main()
    main_opened()
    main_noise()
    main_house()
