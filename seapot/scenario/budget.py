"""What a scenario asks of a run, checked against the bounds of seapot.scenario.limits.

The loader calls `check_budget(scenario)` last, so `seapot validate` and `seapot run` refuse the
same files: those `seapot run --quick` could not finish in bounded time and memory. Each check
has a cost model stated with its limit (docs/security.md):

- episodes and agent steps of a quick run (every episode counted at its step limit), R-MAX
  source learning included;
- Dyna-Q's simulated updates per real step, and over the whole quick run;
- the change detectors' run-length bins, and their memory (32 bytes x run_cap a state seen);
- memory of the tables a run builds (measured: about 3 kB a state in voxelhome, 5 actions);
- actions named by a method's parameters, against the env's action space;
- from every start a random start can draw, the task's goal can be reached (a search on the
  env's transition table), in the source and the target world.

`check_reachable` is the last one; it needs the transition table, so it runs only after the
memory estimate has said the table fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from seapot.scenario import limits as L
from seapot.scenario.schema import ScenarioError

if TYPE_CHECKING:
    from seapot.scenario.spec import Scenario


def _gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"


def quick_learn_episodes(learn: int | None, given: int | None) -> int | None:
    """R-MAX source episodes of a quick run: [run.quick] learn_episodes, else at most QUICK_LEARN_EPISODES."""
    if not learn:
        return None
    return given if given is not None else min(learn, L.QUICK_LEARN_EPISODES)


def check_budget(sc: Scenario, learn_given: bool = False) -> Scenario:
    """Raise ScenarioError for a setting `run --quick` could not run within the bounds.

    The default quick source learning (`learn_given` False: no [run.quick] learn_episodes) is
    not refused but shortened to what the step budget leaves: the scenario returned is `sc`,
    or a copy whose `quick` says so."""
    import dataclasses

    from seapot.registry import get_method

    path = str(sc.path)
    env = sc.make_env().unwrapped
    n_states, n_actions, max_steps = int(env.n_states), int(env.action_space.n), int(env.max_steps)
    quick = sc.settings(True)
    methods = sc.methods(True)
    parts = [f"{quick.runs} x {eps} of {m}" for m, eps in methods]
    episodes = quick.runs * sum(eps for _, eps in methods)
    if episodes > L.QUICK_MAX_EPISODES:
        raise ScenarioError(path, "run.quick", f"a quick run has {episodes:,} episodes ({', '.join(parts)}); "
                            f"at most {L.QUICK_MAX_EPISODES:,}: lower [run.quick] runs or episodes")
    steps = episodes * max_steps
    learn = sc.quick.learn_episodes if any(get_method(m).uses_source for m, _ in methods) else None
    if learn and not learn_given and steps + learn * max_steps > L.QUICK_MAX_STEPS:
        learn = max(1, (L.QUICK_MAX_STEPS - steps) // max_steps)
        sc = dataclasses.replace(sc, quick=dataclasses.replace(sc.quick, learn_episodes=learn))
    learn_steps = (learn or 0) * max_steps
    if steps + learn_steps > L.QUICK_MAX_STEPS:
        what = f"{episodes:,} episodes x {max_steps:,} steps (the step limit)"
        if learn_steps:
            what += f" + {learn:,} R-MAX source episodes x {max_steps:,}"
        raise ScenarioError(path, "run.quick", f"a quick run may take {steps + learn_steps:,} agent steps ({what}); "
                            f"at most {L.QUICK_MAX_STEPS:,}: lower [run.quick] episodes or learn_episodes, or "
                            "task.max_steps")
    params = {m: (sc.params if m == sc.method else {}) for m, _ in methods}
    memory = n_states * L.BYTES_PER_STATE
    for method, p in params.items():
        memory += _method(sc, method, p, n_states, n_actions, steps, path)
    if memory > L.QUICK_MAX_BYTES:
        raise ScenarioError(path, "task", f"a quick run needs about {_gb(memory)} ({n_states:,} states x about "
                            f"{L.BYTES_PER_STATE:,} bytes, tables and agents); at most {_gb(L.QUICK_MAX_BYTES)}: "
                            "a smaller world or fewer task variables (goals, places)")
    if sc.start is None:
        for label, make in (("source", sc.make_source_env), ("target", sc.make_env)):
            check_reachable(path, label, make().unwrapped)
    return sc


def _method(sc: Scenario, method: str, params: dict[str, Any], n_states: int, n_actions: int,
            steps: int, path: str) -> int:
    """Check one method's parameters; returns the memory they add (bytes)."""
    from seapot.registry import get_method

    extra = 0
    planning = params.get("planning_steps")
    if planning is not None:
        if planning > L.MAX_PLANNING_STEPS:
            raise ScenarioError(path, "agent.planning_steps", f"{planning:,} simulated updates a real step; at most "
                                f"{L.MAX_PLANNING_STEPS:,} (the textbook's largest is 50)")
        if planning * steps > L.MAX_PLANNING_UPDATES:
            raise ScenarioError(path, "agent.planning_steps", f"{planning:,} updates a step x up to {steps:,} quick "
                                f"steps is {planning * steps:,} updates; at most {L.MAX_PLANNING_UPDATES:,}")
    actions = params.get("actions")
    if actions is not None:
        for i, a in enumerate(actions):
            if not 0 <= a < n_actions:
                from voxelhome.env import Actions

                names = ", ".join(f"{int(x)} {x.name.lower()}" for x in Actions)
                raise ScenarioError(path, f"agent.actions[{i}]", f"action {a} is not one of the env's {n_actions} "
                                    f"actions ({names})")
        if len(set(actions)) != len(actions):
            raise ScenarioError(path, "agent.actions", f"names an action twice: {list(actions)}")
    library = params.get("library_size")
    if library is not None and library > L.MAX_LIBRARY_SIZE:
        raise ScenarioError(path, "agent.library_size", f"{library:,} source worlds to solve; at most "
                            f"{L.MAX_LIBRARY_SIZE}")
    if get_method(method).uses_library:
        extra += int(library or 4) * n_states * L.BYTES_PER_LIBRARY_STATE
    detector = params.get("detector")
    if _uses_detector(method, params):
        run_cap = int((detector or {}).get("run_cap", 16))
        if run_cap > L.MAX_RUN_CAP:
            raise ScenarioError(path, "agent.detector.run_cap", f"{run_cap:,} run-length bins; at most "
                                f"{L.MAX_RUN_CAP:,} (the default is 16; memory is 32 bytes x run_cap a state, "
                                f"{_gb(32 * run_cap)} a state here)")
        seen = min(n_states, steps + 1)
        need = 32 * run_cap * seen
        if need > L.DETECTOR_MAX_BYTES:
            raise ScenarioError(path, "agent.detector.run_cap", f"the change detectors may need {_gb(need)} "
                                f"(32 bytes x run_cap {run_cap:,} x {seen:,} states seen); at most "
                                f"{_gb(L.DETECTOR_MAX_BYTES)}")
        extra += need
    return extra


def _uses_detector(method: str, params: dict[str, Any]) -> bool:
    """Whether the method runs the sensor changepoint detectors (SEAPoT's "bocpd" signal)."""
    import dataclasses

    from seapot.registry import get_method

    fields = {f.name: f.default for f in dataclasses.fields(get_method(method).params_class)}
    if "detector" not in fields:
        return False
    return "bocpd" in tuple(params.get("signals", fields.get("signals", ())))


def check_reachable(path: str, label: str, env: Any) -> None:
    """Every state a random start can draw can reach the task's end with success.

    Success is an episode-ending transition with a positive reward (voxelhome pays +20 at the
    goal, a Malmo mission its best end); the search runs backwards on the env's transition table
    from the states that have one, over every transition with positive probability that does
    not end the episode."""
    from scipy import sparse
    from scipy.sparse import csgraph

    table = env.transition_table()
    S = table.next_state.shape[0]
    live = table.prob > 0
    good = (live & table.done & (table.reward > 0)).any(axis=(1, 2))
    step = live & ~table.done
    src = np.broadcast_to(np.arange(S)[:, None, None], step.shape)[step]
    dst = table.next_state[step]
    rows = np.concatenate([dst, np.full(int(good.sum()), S)])  # reverse edges, and a root -> goal states
    cols = np.concatenate([src, np.flatnonzero(good)])
    graph = sparse.csr_matrix((np.ones(rows.size, np.int8), (rows, cols)), shape=(S + 1, S + 1))
    can = np.zeros(S + 1, bool)
    can[csgraph.breadth_first_order(graph, S, directed=True, return_predecessors=False)] = True
    starts = random_starts(env, table)
    stuck = np.flatnonzero(starts & ~can[:S])
    if stuck.size:
        s = int(stuck[0])
        x, y, heading = env.pose(s)
        _, _, _, d = env.decode(s)
        goal = env.goals[int(d)] if env.goals else "the task's end"
        raise ScenarioError(path, "task.start", f"with a random start, {stuck.size:,} of {int(starts.sum()):,} start "
                            f"states cannot reach the goal in the {label} world (e.g. ({x}, {y}) facing "
                            f"{heading.label}, goal {goal!r}); every episode starting there would fail: open a "
                            "way, or give a fixed task.start = [x, y, heading]")


def random_starts(env: Any, table: Any) -> np.ndarray:
    """bool (S,): the states `VoxelHomeEnv.reset` may start in without a fixed start: a free,
    non-terminal pose, with the task variables (item place, destination or goal) it may draw."""
    S = table.next_state.shape[0]
    s = np.arange(S)
    absorbing = (table.done[:, :, 0] & (table.next_state[:, :, 0] == s[:, None]) & (table.prob[:, :, 0] == 1.0)).all(axis=1)
    ok = env.standable_states() & ~absorbing
    cell, _, p, d = env.decode(s)
    hazard = env.world.hazard.T.reshape(-1)
    ok &= ~hazard[cell]
    task = env.task
    if env.places:
        places = list(env.places)
        src = [places.index(task.source)] if getattr(task, "source", None) else list(range(len(places)))
        p_ok = np.zeros(env.n_p, bool)
        if getattr(env, "_start_held", False):
            p_ok[env.held] = True
        else:
            p_ok[src] = True
        dst = getattr(task, "destination", None)
        pd = np.zeros((env.n_p, env.n_d), bool)
        for i in src:
            for j in ([places.index(dst)] if dst else [k for k in range(len(places)) if k != i]):
                pd[env.held if getattr(env, "_start_held", False) else i, j] = True
        ok &= pd[p, d] & p_ok[p]
    else:
        goal = getattr(task, "goal", None)
        if goal is not None and goal in env.goals:
            ok &= d == env.goals.index(goal)
    return ok
