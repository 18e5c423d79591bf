"""A throwaway run that touches every kernel a method uses: an obstacle where the agent is about
to walk, stepped until a local policy is solved.

The viewer used to run it before each method's first run, so that the first detected change did
not freeze the agent while numba compiled; on a cold cache that kept a visitor looking at a
still house for 15 s. Now the kernels run as Python until compiled (`web.precompile`), and
`web.precompile.record` runs this for every method to list which kernels, with which argument
types, the second process should compile. `warm_up` still compiles a method's kernels in this
process (once per method).
"""

from __future__ import annotations

import threading
import time
import warnings

from seapot.events import EventBus, EventRecorder
from voxelhome.errors import WorldEditError
from voxelhome.world import HEADING_DX, HEADING_DY

FORWARD = 0
_done: set[str] = set()
_lock = threading.Lock()


def warm_up(scenario, methods, params: dict, max_steps: int = 400) -> dict[str, float]:
    """Run each method briefly on a copy of `scenario` with one obstacle in its way.

    Args:
        scenario: a `web.scenarios.ViewerScenario`.
        methods: method names to warm (each once per process).
        params: the method parameters (as the viewer passes them to `ViewerScenario.start`).
        max_steps: at most this many steps per method.

    Returns:
        Seconds spent per method warmed now (empty when all were warm already). A method whose
        copy fails to run (an unknown name, bad parameters) is left out; its real run will say why.
    """
    spent: dict[str, float] = {}
    with _lock:
        for method in methods:
            if method in _done:
                continue
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    _run(scenario, method, params, max_steps)
            except Exception:  # never the warm-up's to fail a start: the real run says what is wrong
                continue
            _done.add(method)
            spent[method] = time.perf_counter() - t0
    return spent


def _run(scenario, method: str, params: dict, max_steps: int) -> None:
    bus = EventBus()
    seen = EventRecorder(("change_detected", "local_policy_solved"))
    bus.subscribe(seen)
    env, agent, driver, schedule = scenario.start(method, params, bus)
    try:
        base = env.unwrapped
        world = base.world
        policy = getattr(agent, "source_policy", None)
        if policy is None:  # no transfer: its kernels compile in its first few plans
            max_steps = min(max_steps, 40)
        placed = False
        driver.reset()
        for _ in range(max_steps):
            if not placed and (policy is None or int(policy[driver.state]) == FORWARD):
                placed = _block_ahead(base, world)
            schedule.apply_due(driver)
            driver.step()
            if seen.of("local_policy_solved") or (policy is None and seen.of("change_detected")):
                break
    finally:
        env.close()


def _block_ahead(env, world) -> bool:
    from web.checks import edit_problem

    x, y, heading = env.pose(env.state)
    ax, ay = x + HEADING_DX[heading], y + HEADING_DY[heading]
    if not world.inside(ax, ay) or world.is_blocked(ax, ay) or edit_problem(env, ax, ay) is not None:
        return False
    try:
        world.place(ax, ay, "obstacle")
    except WorldEditError:
        return False
    return True
