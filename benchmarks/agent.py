"""SEAPoT's own costs on the Minecraft-like house (sub-space extraction for n = 1..6, against a
plain-Python BFS baseline measured in the same run; whole episodes per second), and how any
method meets the transfer targets on seeded target tasks.

Targets: extraction under 2 ms at n = 4 (issue 5). Transfer: on a passage blocked on the
source's way, the first episode succeeds in at least 95% of seeds and the first three
episodes average within half an optimal episode's cost of the optimum.
Run: python benchmarks/agent.py [--repeats R] [--episodes E]   (timing, then transfer)
     python benchmarks/agent.py --transfer [--quick] [--methods seapot,model_transfer] [--seeds N]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import time
from collections import deque
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import voxelhome  # noqa: F401
from voxelhome.house import House
from seapot.driver import Driver
from seapot.mdp import TabularMDP, solve
from seapot.policy_evaluation import return_moments, start_distribution
from seapot.registry import make_agent
from seapot.potentials import SourceValuePotential
from seapot.source import SourceKnowledge
from seapot.subspace import Reachability, extract_subspace
from seapot.transfer import SeapotAgent, SeapotConfig

NAV = np.array([0, 1, 2])


def python_closure(reach: Reachability, state: int, n: int) -> set[int]:
    """The textbook BFS with Python sets: the baseline the vectorised one is compared with."""
    seen, todo = {state}, deque([(state, 0)])
    while todo:
        s, d = todo.popleft()
        if d == n:
            continue
        for a in NAV:
            for k in range(reach.succ.shape[2]):
                if reach.known[s, a, k]:
                    t = int(reach.succ[s, a, k])
                    if t not in seen:
                        seen.add(t)
                        todo.append((t, d + 1))
    return seen


def median_us(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def timing(repeats: int, episodes: int) -> None:
    """Extraction against the Python BFS, then SEAPoT's episodes per second with moved sofas."""
    env = gym.make("voxelhome/Minecraft-v0")
    source = SourceKnowledge.from_model(env, np.random.default_rng(0))
    reach = Reachability.from_csr(source.reach_ptr, source.reach_next, source.n_states, source.n_actions)
    potential = SourceValuePotential(source.value)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    free = u.world.free_cells()
    starts = [u.encode(u._cell_index(*free[i]), int(rng.integers(4)), 0, 1) for i in rng.integers(len(free), size=32)]

    print(f"sub-space extraction on Minecraft-v0 ({source.n_states:,} states), median of {repeats}")
    print(f"{'n':>2} {'|C|':>5} {'|F|':>5} {'seapot us':>10} {'python BFS us':>14} {'ratio':>6}")
    for n in range(1, 7):
        it = iter(starts * (repeats // len(starts) + 1))
        t_vec = median_us(lambda: extract_subspace(reach, next(it), n, NAV, potential), repeats)
        it2 = iter(starts * (repeats // len(starts) + 1))
        t_py = median_us(lambda: python_closure(reach, next(it2), n), max(repeats // 5, 20))
        sub = extract_subspace(reach, starts[0], n, NAV, potential)
        print(f"{n:>2} {sub.size:>5} {len(sub.frontier):>5} {t_vec:>10.1f} {t_py:>14.1f} {t_py / t_vec:>6.1f}")
        if n == 4:
            at4 = t_vec
    print(f"\nn = 4: {at4 / 1000:.3f} ms ({'meets' if at4 < 2000 else 'misses'} the target of < 2 ms)")

    target = gym.make("voxelhome/Minecraft-v0")
    for x, y in [(29, 16), (29, 17), (29, 18), (16, 9), (17, 9)]:
        target.unwrapped.world.place(x, y, "sofa")
    agent = SeapotAgent(source, config=SeapotConfig(), rng=np.random.default_rng(1), env=target)
    driver = Driver(target, agent, seed=3)
    rates, steps = [], 0
    t_all = time.perf_counter()
    for _ in range(episodes):
        t0 = time.perf_counter()
        _, t, _ = driver.run_episode()
        rates.append(t / (time.perf_counter() - t0))
        steps += t
    elapsed = time.perf_counter() - t_all
    print(f"\nSEAPoT on Minecraft-v0 with moved sofas: {episodes / elapsed:.1f} episodes/s, "
          f"{steps / elapsed:,.0f} steps/s overall (median episode {statistics.median(rates):,.0f} steps/s), "
          f"{agent.changes_detected} changes, {agent.exploration_steps} exploration steps")


# ---- transfer targets --------------------------------------------------------------------------
# Each case is a source world and a target made from it; every method is run from the same
# exact source knowledge, with the same seeds, and scored against the target's exact optimum.

TWO_ROOMS = House(
    name="two_rooms",
    description="Two rooms joined by a near and a far doorway; shutting the near one costs 13 steps.",
    plan=[
        "#############",
        "#.....#.....#",
        "#.....D....1#",
        "#.....#.....#",
        "#.....#.....#",
        "#.....#.....#",
        "#.....#.....#",
        "#.....D.....#",
        "#############",
    ],
    landmarks={"1": "goal"},
)
# The two rooms with the far doorway walled up: the target shuts the near one and opens the
# wall at (6, 7), a passage the source never had, 5 cells from the change (outside its closure).
TWO_ROOMS_WALLED = dataclasses.replace(
    TWO_ROOMS, name="two_rooms_walled",
    description="Two rooms joined by one doorway at (6, 2); (6, 7) is wall.",
    plan=[row if i != 7 else row[:6] + "#" + row[7:] for i, row in enumerate(TWO_ROOMS.plan)])
# The two rooms joined only at the far doorway (6, 7): from (2, 2) the way round is long. The
# target opens the wall at (6, 1): no pose the source's policy reaches from (2, 2) has it in its
# sensor's view (the other cells of the wall at x = 6 are seen from 8-10 of them).
TWO_ROOMS_FAR = dataclasses.replace(
    TWO_ROOMS, name="two_rooms_far", description="Two rooms joined by one doorway at (6, 7).",
    plan=[row if i != 2 else row[:6] + "#" + row[7:] for i, row in enumerate(TWO_ROOMS.plan)])
FROZEN_SOURCE = ["SFFF", "FHFH", "FFFH", "HFFG"]  # FrozenLake's own 4x4 map
FROZEN_TARGET = ["SFFF", "FHFH", "FHFH", "FFFG"]  # a hole on the source's way, one filled in
FROZEN8_SOURCE = ["SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG"]
# A hole at (3, 6), the fourth most visited cell of the source's optimal policy (its success
# there falls from 0.739 to 0.105; the target's optimum is 0.816).
FROZEN8_TARGET = [row if i != 3 else "FFFFFHHF" for i, row in enumerate(FROZEN8_SOURCE)]


@dataclass(frozen=True)
class Case:
    """A source task and its target: `target_kwargs` over `kwargs`, then `cells` blocked."""

    title: str
    env_id: str
    kwargs: dict = field(default_factory=dict)
    cells: tuple[tuple[int, int], ...] = ()
    block: str = "obstacle"
    target_kwargs: dict = field(default_factory=dict)
    cleared: tuple[tuple[int, int], ...] = ()  # emptied in the target (walls opened)
    source_cells: tuple[tuple[int, int], ...] = ()  # blocked in the source only (taken away)

    def make(self, target: bool = True):
        env = gym.make(self.env_id, **{**self.kwargs, **(self.target_kwargs if target else {})})
        world = getattr(env.unwrapped, "world", None)
        for x, y in self.cleared if target else ():
            world.remove(x, y)
        for x, y in self.cells if target else self.source_cells:
            world.place(x, y, self.block)
        return env

    def source(self) -> SourceKnowledge:
        return SourceKnowledge.from_model(self.make(target=False), np.random.default_rng(0))

    @property
    def freed(self) -> set[tuple[int, int]]:
        """Cells blocked in the source and free in the target (the shortcuts)."""
        return set(self.cleared) | set(self.source_cells)


def blocked_cases() -> list[Case]:
    """Table (a): a passage on the source's way shut, from a fixed start."""
    house, study = "voxelhome/House-v0", {"kind": "navigate", "goal": "study"}
    pnp = {"kind": "pick_and_place", "source": "kitchen", "destination": "study"}
    return [
        Case("household pick-and-place kitchen -> study from (2, 7, north), doorway (2, 4) shut",
             house, {"house": "household", "task": pnp, "start": (2, 7, 0)}, ((2, 4),)),
        Case("household navigate to the study from (2, 7, east), doorway (4, 6) shut",
             house, {"house": "household", "task": study, "start": (2, 7, 1)}, ((4, 6),)),
        Case("two rooms, navigate from (2, 2, east), near doorway (6, 2) shut (the far one: +13 steps)",
             house, {"house": TWO_ROOMS, "task": {"kind": "navigate", "goal": "goal"}, "start": (2, 2, 1)},
             ((6, 2),)),
        Case("Minecraft-like house, navigate kitchen (2, 2, east) -> bathroom, doorway (11, 9) shut",
             house, {"house": "minecraft", "task": {"kind": "navigate", "goal": "bathroom"}, "start": (2, 2, 1)},
             ((11, 9),)),
    ]


def sofa_case() -> Case:
    """Table (b): the experiments' household target (claim 3), random starts and tasks."""
    from seapot.experiments.claims import TARGETS

    sofa = TARGETS["household"]
    return Case("household pick-and-place, " + sofa.description, "voxelhome/Household-v0", {}, sofa.cells, sofa.block)


def frozenlake_cases() -> list[Case]:
    """Table (c): a peer env without sensors, deterministic and slippery, and the 8x8 lake."""
    return [Case(f"FrozenLake-v1 4x4, {'slippery' if slip else 'not slippery'}", "FrozenLake-v1",
                 {"desc": FROZEN_SOURCE, "is_slippery": slip}, target_kwargs={"desc": FROZEN_TARGET})
            for slip in (False, True)] + [
        Case("FrozenLake-v1 8x8, slippery, a hole at (3, 6) on the source's way", "FrozenLake-v1",
             {"desc": FROZEN8_SOURCE, "is_slippery": True}, target_kwargs={"desc": FROZEN8_TARGET})]


def removed_case() -> Case:
    """Table (d): the household sofa of (b) in the source, taken away in the target: a shortcut."""
    sofa = sofa_case()
    return Case("household pick-and-place, the sofa of (b) taken away", "voxelhome/Household-v0", {},
                block=sofa.block, source_cells=sofa.cells)


def renovated_case() -> Case:
    """Table (e): claim 5's renovated T2 (taxi navigation to blue: walls opened, furniture added)."""
    from seapot.experiments.claims import TASKS

    t2 = TASKS[2]
    return Case("taxi navigate to blue, renovated T2: " + t2.description, "voxelhome/House-v0",
                {"house": "taxi", "task": {"kind": "navigate", "goal": "blue"}}, t2.cells, t2.block,
                cleared=t2.cleared)


def opened_cases() -> list[Case]:
    """Table (f): a passage shut while another opens where the source had a wall, outside the
    change's closure: the patched model says the goal cannot be reached."""
    nav = {"kind": "navigate", "goal": "goal"}
    return [Case("two rooms, navigate from (2, 2, east): the doorway (6, 2) shut, the wall (6, 7) opened",
                 "voxelhome/House-v0", {"house": TWO_ROOMS_WALLED, "task": nav, "start": (2, 2, 1)}, ((6, 2),),
                 cleared=((6, 7),)),
            Case("household, navigate to the study from (2, 7, east): doorway (4, 6) shut, wall (4, 9) opened",
                 "voxelhome/House-v0", {"house": "household", "task": {"kind": "navigate", "goal": "study"},
                                        "start": (2, 7, 1)}, ((4, 6),), cleared=((4, 9),))]


def hidden_case() -> Case:
    """Table (g): a shortcut opened out of the sensor's sight: only active exploration finds it."""
    return Case("two rooms joined at (6, 7), navigate from (2, 2, east); the wall (6, 1) opened",
                "voxelhome/House-v0", {"house": TWO_ROOMS_FAR, "task": {"kind": "navigate", "goal": "goal"},
                                       "start": (2, 2, 1)}, cleared=((6, 1),))


@dataclass
class Reference:
    """The target's true model, start distribution and optimal policy: exact scores."""

    mdp: TabularMDP
    policy: np.ndarray
    start: np.ndarray
    horizon: int

    def value(self, policy: np.ndarray, start: np.ndarray | None = None) -> float:
        """Expected undiscounted episode return (as the episodes report it) within the limit."""
        return return_moments(self.mdp, policy, self.start if start is None else start, self.horizon)[0]

    def steps(self, policy: np.ndarray) -> float:
        """Expected episode length: the same evaluation with a reward of 1 per step."""
        m = self.mdp
        ones = TabularMDP(m.next_state, m.prob, np.ones_like(m.reward), m.done)
        return return_moments(ones, policy, self.start, self.horizon)[0]


def reference(case: Case, samples: int = 4096) -> Reference:
    """As the experiments score a target (`target_reference`): gamma-0.95 optimal policy."""
    env = case.make()
    u = env.unwrapped
    mdp = (TabularMDP.from_transition_table(u.transition_table()) if hasattr(u, "transition_table")
           else TabularMDP.from_gymnasium_env(env))
    horizon = getattr(u, "max_steps", None) or env.spec.max_episode_steps
    return Reference(mdp, solve(mdp).policy, start_distribution(case.make(), samples), int(horizon))


@dataclass
class Run:
    returns: np.ndarray
    success: np.ndarray  # the episode ended with a positive reward: the goal, not a hole
    starts: np.ndarray  # first state of each episode
    agent: object
    seconds: float
    through: np.ndarray  # the episode stood on a cell the target freed (`Case.freed`)


def parse_method(text: str) -> tuple[str, dict]:
    """`seapot:explorer=qlearning;n=4` -> ("seapot", {"explorer": "qlearning", "n": 4}).

    Any registered method: `seapot-paper` is SEAPoT as the paper describes it, `no_subspace`
    the default without sub-spaces.
    """
    name, _, rest = text.partition(":")
    params = {}
    for item in filter(None, rest.split(";")):
        key, _, value = item.partition("=")
        try:
            params[key] = json.loads(value)
        except ValueError:
            params[key] = value
    return name, params


def run(case: Case, method: str, seed: int, episodes: int, source: SourceKnowledge) -> Run:
    """One seeded run of `method` (see `parse_method`) in the case's target."""
    t0 = time.perf_counter()
    name, params = parse_method(method)
    env = case.make()
    agent = make_agent(name, env, source=source, seed=seed, **params)
    driver = Driver(env, agent, seed=seed)
    cells = getattr(env.unwrapped, "state_cells", None)
    freed = case.freed
    returns, success, starts, through = [], [], [], []
    for _ in range(episodes):
        starts.append(driver.reset())
        went = False
        while not driver.done:
            last = driver.step()
            if freed and not went:
                went = tuple(int(v) for v in cells(np.array([last.next_state]))[0]) in freed
        returns.append(driver.total_reward)
        success.append(last.terminated and last.reward > 0)
        through.append(went)
    return Run(np.array(returns), np.array(success), np.array(starts), agent, time.perf_counter() - t0,
               np.array(through))


def _explored(runs: list[Run]) -> str:
    steps = [getattr(r.agent, "exploration_steps", None) for r in runs]
    return "-" if any(s is None for s in steps) else f"{np.mean(steps):.0f}"


def _yes(ok: bool) -> str:
    return "yes" if ok else "NO"


def blocked_table(methods: list[str], seeds: int, cases: list[Case] | None = None, label: str = "a",
                  what: str = "blocked passages") -> None:
    """(a), (f) First-episode success and the first three episodes against the optimum."""
    print(f"\n({label}) {what}: {seeds} seeds, 3 episodes each. Targets: first-episode success >= 0.95 "
          "((f): 0.9); mean of the first 3 episodes >= bound = optimum - expected optimal steps / 2")
    for i, case in enumerate(blocked_cases() if cases is None else cases, 1):
        source, ref = case.source(), reference(case, samples=64)
        opt, steps = ref.value(ref.policy), ref.steps(ref.policy)
        bound = opt - steps / 2
        print(f"\n{i}. {case.title}\n   optimum {opt:.1f} ({steps:.1f} steps expected), bound {bound:.1f}; "
              f"the source policy unadapted: {ref.value(source.source_policy):.1f}")
        print(f"   {'method':<28}{'1st success':>12}{'first-3 mean [95%]':>24}{'succ ok':>8}{'in bound':>9}"
              f"{'explore steps':>14}{'s/run':>7}")
        need = 0.95 if label == "a" else 0.9
        for m in methods:
            runs = [run(case, m, seed, 3, source) for seed in range(seeds)]
            first = np.mean([r.success[0] for r in runs])
            mean3 = np.array([r.returns[:3].mean() for r in runs])
            print(f"   {m:<28}{first:>12.2f}{_interval(mean3):>24}{_yes(first >= need):>8}"
                  f"{_yes(mean3.mean() >= bound):>9}{_explored(runs):>14}{np.mean([r.seconds for r in runs]):>7.2f}")


def sofa_table(methods: list[str], seeds: int, episodes: int) -> None:
    """(b) Where learning ends: the last episodes and the final policy, exactly."""
    from seapot.experiments.claims import converged
    from seapot.run.record import final_policy

    case = sofa_case()
    source, ref = case.source(), reference(case)
    opt = ref.value(ref.policy)
    slices = case.make().unwrapped.task_slices
    print(f"\n(b) {case.title}: {seeds} seeds x {episodes} episodes, random start and task")
    print(f"   optimum over the start distribution {opt:.1f} (as the experiments compute it); 'met': "
          "restricted to the task slices (item place, destination) the run started episodes in")
    print(f"   {'method':<28}{'last-10':>8}{'conv.':>6}{'success':>8}{'final met':>10}{'opt met':>8}"
          f"{'final all':>10}{'explore':>8}{'s/run':>7}")
    for m in methods:
        runs = [run(case, m, seed, episodes, source) for seed in range(seeds)]
        last = np.mean([r.returns[-10:].mean() for r in runs])
        met, fin_met, fin_all = [], [], []
        for r in runs:
            start = ref.start * np.isin(np.arange(ref.start.size) % slices, r.starts % slices)
            start /= start.sum()
            policy = final_policy(r.agent)
            met.append(ref.value(ref.policy, start))
            fin_met.append(ref.value(policy, start) if policy is not None else np.nan)
            fin_all.append(ref.value(policy) if policy is not None else np.nan)
        print(f"   {m:<28}{last:>8.1f}{_yes(converged({'mean': last}, opt)):>6}"
              f"{np.mean([r.success.mean() for r in runs]):>8.2f}{np.mean(fin_met):>10.1f}{np.mean(met):>8.1f}"
              f"{np.mean(fin_all):>10.1f}{_explored(runs):>8}{np.mean([r.seconds for r in runs]):>7.1f}")


def frozenlake_table(methods: list[str], seeds: int, episodes: int) -> None:
    """(c) Success over episodes 10..end against the optimal policy's exact success rate."""
    print(f"\n(c) FrozenLake-v1, source map {FROZEN_SOURCE} -> target {FROZEN_TARGET}: {seeds} seeds x "
          f"{episodes} episodes; optimum = the exact probability that the target's optimal (gamma 0.95) "
          "policy reaches G within the step limit")
    for case in frozenlake_cases():
        source, ref = case.source(), reference(case, samples=16)
        print(f"\n   {case.title}: optimum success {ref.value(ref.policy):.3f} "
              f"(the source policy unadapted: {ref.value(source.source_policy):.3f})")
        print(f"   {'method':<28}{'1st success':>12}{f'success 10-{episodes}':>15}{'s/run':>7}")
        for m in methods:
            runs = [run(case, m, seed, episodes, source) for seed in range(seeds)]
            print(f"   {m:<28}{np.mean([r.success[0] for r in runs]):>12.2f}"
                  f"{np.mean([r.success[10:].mean() for r in runs]):>15.3f}{np.mean([r.seconds for r in runs]):>7.2f}")


def _interval(x: np.ndarray) -> str:
    """Mean and normal 95% interval over runs."""
    x = np.asarray(x, dtype=np.float64)
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else 0.0
    return f"{x.mean():.1f} [{x.mean() - half:.1f}, {x.mean() + half:.1f}]"


def long_table(label: str, case: Case, methods: list[str], seeds: int, episodes: int, target: str) -> None:
    """(d), (e), (g): whole runs in a target where something was taken away: the average, the
    first 5 and last 10 episodes, the final policy's exact value, the worst run, and the
    episode the agent first went through a freed cell."""
    from seapot.run.record import final_policy

    source, ref = case.source(), reference(case)
    opt = ref.value(ref.policy)
    print(f"\n({label}) {case.title}: {seeds} seeds x {episodes} episodes; optimum {opt:.2f}, the source policy "
          f"unadapted {ref.value(source.source_policy):.1f}. Target: {target}")
    print(f"   {'method':<34}{'average [95%]':>22}{'first 5':>9}{'last 10':>9}{'worst last 10':>14}"
          f"{'final':>8}{'found (ep.)':>12}{'explore':>8}{'s/run':>7}")
    for m in methods:
        runs = [run(case, m, seed, episodes, source) for seed in range(seeds)]
        R = np.array([r.returns for r in runs])
        finals = [ref.value(p) for p in (final_policy(r.agent) for r in runs) if p is not None]
        found = [int(np.argmax(r.through)) + 1 if r.through.any() else None for r in runs]
        got = [f for f in found if f is not None]
        found_text = f"{len(got)}/{seeds}, {np.median(got):.0f}" if got else f"0/{seeds}"
        print(f"   {m:<34}{_interval(R.mean(axis=1)):>22}{R[:, :5].mean():>9.1f}{R[:, -10:].mean():>9.1f}"
              f"{R[:, -10:].mean(axis=1).min():>14.1f}{np.mean(finals) if finals else float('nan'):>8.1f}"
              f"{found_text:>12}{_explored(runs):>8}{np.mean([r.seconds for r in runs]):>7.2f}")


TABLES = "abcdefg"


def transfer(methods: list[str], seeds: int, sofa_seeds: int, sofa_episodes: int, tables: str = TABLES,
             long_seeds: int = 20) -> None:
    """The tables asked for, and how long each took."""
    sofa_methods = methods + (["seapot:explorer=qlearning"] if "seapot" in methods else [])
    active = ["seapot:active_epsilon=0.01", "seapot:active_epsilon=0.03"] if "seapot" in methods else []
    jobs = {
        "a": lambda: blocked_table(methods, seeds),
        "b": lambda: sofa_table(sofa_methods, sofa_seeds, sofa_episodes),
        "c": lambda: frozenlake_table(methods, 5, 50),
        "d": lambda: long_table("d", removed_case(), methods, long_seeds, 100,
                                "average at least model transfer's; final policy within 1% of the optimum"),
        "e": lambda: long_table("e", renovated_case(), methods, long_seeds, 100,
                                "in every run the last 10 episodes within 5 of the optimum"),
        "f": lambda: blocked_table(methods, seeds, opened_cases(), "f", "passages shut while a wall opens"),
        "g": lambda: long_table("g", hidden_case(), methods + active, long_seeds, 100,
                                "found by active exploration: the episode it is found, the cost against model transfer"),
    }
    times = {}
    for label in tables:
        t0 = time.perf_counter()
        jobs[label]()
        times[label] = time.perf_counter() - t0
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print("\ntiming: " + ", ".join(f"({k}) {v:.0f} s" for k, v in times.items())
          + f", {sum(times.values()):.0f} s in all, one process ({cores} cores here); s/run includes "
          "the agent's construction (SEAPoT's detectors, model transfer's first solve)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--transfer", action="store_true", help="only the transfer targets")
    parser.add_argument("--quick", action="store_true", help="5 seeds in (a) instead of 30")
    parser.add_argument("--tables", default=TABLES, help=f"which transfer tables, of {TABLES!r}")
    parser.add_argument("--long-seeds", type=int, default=20, help="seeds in (d), (e) and (g)")
    parser.add_argument("--methods", default="seapot-paper,seapot,no_subspace,model_transfer,source",
                        help="comma-separated registry names, with parameters as name:key=value;key=value")
    parser.add_argument("--seeds", type=int, default=None, help="seeds in (a) (default 30, --quick 5)")
    parser.add_argument("--sofa-seeds", type=int, default=None, help="seeds in (b) (default 5)")
    parser.add_argument("--sofa-episodes", type=int, default=100)
    args = parser.parse_args()
    if not args.transfer:
        timing(args.repeats, args.episodes)
    seeds = args.seeds or (5 if args.quick else 30)
    sofa_seeds = args.sofa_seeds or 5
    transfer(args.methods.split(","), seeds, sofa_seeds, args.sofa_episodes, args.tables, args.long_seeds)


if __name__ == "__main__":
    main()
