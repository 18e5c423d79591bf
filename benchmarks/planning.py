"""Planning speed: a full solve of the Minecraft-like house against pymdptoolbox, R-MAX
replanning per newly known pair, and whole R-MAX episodes (issue 3).

Targets: the full solve in at most a fifth of pymdptoolbox's `ValueIteration` solve loop on the
same arrays; R-MAX replanning after one newly known pair at a median of at most 10 ms (and the
95th percentile printed); steps per second of R-MAX learning on the household and the house.

pymdptoolbox's constructor validates P with dense (S, S) arrays (minutes and tens of GB at
63,360 states) and bounds its iterations with a loop over all states, so the benchmark skips
its `__init__`, sets the attributes its `run()` reads (P as one scipy CSR matrix per action,
R per action), and runs exactly as many sweeps as textbook (Jacobi) value iteration from V = 0
needs to guarantee a max-norm error of `--tol`; only `run()` is timed.

The episode rates print R-MAX learning's steps/s beside the env alone's, measured back to back
`--rate-repeats` times, and the median ratio learning / env alone (issue 12: the ratio, not
the absolute rate, is the measure on a machine whose load moves). The env alone replays the
learning run's own resets (seeds included) and actions, so both do the same env work. Random
actions make other episodes, which the env steps at another rate (measured here: the household
steps R-MAX's episodes about 10% faster than random ones, the Minecraft-like house about 10%
slower).

The session rates do the same for R-MAX learning a scenario's target the way the experiments
run it (a RunSession, its driver and events), with every step in Python and with the steps
compiled code can take exactly so taken there (seapot.run.compiled), each against the env
alone replaying its resets and actions.

Run: python benchmarks/planning.py [--steps N] [--replan-steps N] [--repeats R]
     [--rate-repeats R] [--only solve|replan|rates]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import scipy.sparse as sp

import voxelhome  # noqa: F401  (registers the environments)
from seapot import planning
from seapot.envs.contract import make_adapter
from seapot.mdp import TabularMDP, solve
from seapot.rmax import RMaxAgent, RMaxConfig, run_episode

GAMMA = 0.95


def best_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def pymdptoolbox_vi(mdp: TabularMDP, sweeps: int):
    """A ready-to-run mdptoolbox ValueIteration on `mdp`, constructor checks skipped."""
    try:
        from mdptoolbox.mdp import ValueIteration
    except ImportError as exc:  # the bench extra is not installed
        raise SystemExit(f"pymdptoolbox is needed for the baseline: pip install pymdptoolbox ({exc})")
    s_count, a_count, k_count = mdp.next_state.shape
    cont, rsa = mdp.continuation(), mdp.expected_reward()
    rows = np.repeat(np.arange(s_count), k_count)
    P = tuple(sp.csr_matrix((cont[:, a].ravel(), (rows, mdp.next_state[:, a].ravel())),
                            shape=(s_count, s_count)) for a in range(a_count))
    R = tuple(np.ascontiguousarray(rsa[:, a]) for a in range(a_count))

    def make():
        vi = object.__new__(ValueIteration)
        vi.S, vi.A, vi.P, vi.R = s_count, a_count, P, R
        vi.discount, vi.epsilon = GAMMA, 0.01
        vi.max_iter, vi.thresh = sweeps, 0.0  # exactly `sweeps` sweeps
        vi.V, vi.policy, vi.iter, vi.verbose, vi.time = np.zeros(s_count), None, 0, False, None
        return vi
    return make


def memory_bandwidth() -> float:
    """Bytes per second of a streaming read here (numpy sum over 256 MB)."""
    a = np.ones(32 * 1024 * 1024)
    a.sum()
    t, _ = best_time(a.sum, 5)
    return a.nbytes / t


def full_solve(env_id: str, tol: float, repeats: int) -> None:
    env = gym.make(env_id)
    mdp = TabularMDP.from_transition_table(env.unwrapped.transition_table())
    s_count, a_count, _ = mdp.next_state.shape
    succ_per_pair = (mdp.prob > 0).sum(axis=2).mean()
    print(f"== full solve: {env_id}, {s_count:,} states x {a_count} actions, "
          f"{succ_per_pair:.2f} successors per pair, gamma {GAMMA}, tol {tol:g}")
    arrays = planning.PlanningArrays.from_mdp(mdp, order=np.arange(s_count, dtype=np.int32))
    reference, _ = planning.value_iteration(arrays, gamma=GAMMA, tol=1e-11, method="jacobi")
    zeros = np.zeros(s_count)
    planning.value_iteration(arrays, gamma=GAMMA, tol=tol, value0=zeros, method="jacobi")
    t_jac, (v_jac, sweeps) = best_time(lambda: planning.value_iteration(
        arrays, gamma=GAMMA, tol=tol, value0=zeros, method="jacobi"), repeats)

    make = pymdptoolbox_vi(mdp, sweeps)
    runs = []
    for _ in range(max(1, repeats // 2)):
        vi = make()
        t0 = time.perf_counter()
        vi.run()
        runs.append(time.perf_counter() - t0)
    t_tool = min(runs)
    err_tool = np.abs(np.asarray(vi.V) - reference).max()
    print(f"pymdptoolbox ValueIteration.run(): {t_tool:.3f} s for {vi.iter} sweeps "
          f"({1e3 * t_tool / vi.iter:.2f} ms a sweep), max error {err_tool:.1e} "
          "[constructor checks skipped; sweeps matched to Jacobi VI to the same tolerance]")

    solve(mdp, gamma=GAMMA, tol=tol)  # compile / load the kernels
    t_ours, sol = best_time(lambda: solve(mdp, gamma=GAMMA, tol=tol), repeats)
    err_ours = np.abs(sol.value - reference).max()
    layout_arrays = planning.PlanningArrays.from_mdp(mdp)
    t_prep, layout = best_time(layout_arrays.layout, repeats)
    t_kernel, sw = best_time(lambda: layout.solve(
        np.full(s_count, planning.lower_bound(layout_arrays.rsa, GAMMA)), GAMMA, tol, 100_000),
        repeats)
    ratio = t_ours / t_tool
    print(f"seapot solve() end to end:        {t_ours:.3f} s (topological Gauss-Seidel, "
          f"{layout.n_blocks:,} blocks, {sw} sweep-equivalents; of which layout {t_prep * 1e3:.0f} ms, "
          f"kernel {t_kernel * 1e3:.0f} ms), max error {err_ours:.1e}")
    verdict = "meets" if ratio <= 0.2 else "misses"
    print(f"ratio seapot / pymdptoolbox = {ratio:.3f} ({verdict} the target of <= 0.200)")

    bw = memory_bandwidth()
    nbytes = arrays.nbytes_per_sweep
    per_sweep_jac = t_jac / sweeps
    per_sweep_gs = t_kernel / sw
    bound = nbytes / bw
    print(f"one sweep reads {nbytes / 1e6:.1f} MB; streaming read here {bw / 1e9:.1f} GB/s -> "
          f"bound {bound * 1e3:.2f} ms a sweep")
    print(f"  Jacobi sweep (natural order):   {per_sweep_jac * 1e3:.2f} ms = {bound / per_sweep_jac:.0%} "
          "of the bound")
    print(f"  Gauss-Seidel sweep (layout):    {per_sweep_gs * 1e3:.2f} ms = {bound / per_sweep_gs:.0%} "
          "of the bound")
    print(f"  pymdptoolbox sweep:             {t_tool / vi.iter * 1e3:.2f} ms = "
          f"{bound / (t_tool / vi.iter):.0%} of the bound")
    print(f"  against the 0.5 ms a sweep bound quoted in DESIGN.md: Gauss-Seidel "
          f"{0.5e-3 / per_sweep_gs:.0%}, Jacobi {0.5e-3 / per_sweep_jac:.0%}")


def replanning(env_id: str, steps: int, seed: int, baseline_every: int) -> None:
    env = gym.make(env_id)
    adapter = make_adapter(env)
    config = RMaxConfig()
    agent = RMaxAgent(adapter.n_states, adapter.n_actions, config)
    rng = np.random.default_rng(seed)
    print(f"\n== R-MAX replanning: {env_id}, {steps:,} learning steps, m = {config.m}, "
          f"sweep threshold {config.sweep_threshold:g}")
    obs, info = env.reset(seed=seed)
    s = adapter.state(obs, info)
    times, backups, baseline = [], [], []
    for i in range(steps):
        a = agent.act(s, rng)
        obs, r, terminated, truncated, info = env.step(a)
        s2 = adapter.state(obs, info)
        t0 = time.perf_counter()
        newly = agent.observe(s, a, float(r), s2, bool(terminated))
        dt = time.perf_counter() - t0
        if newly:
            times.append(dt)
            backups.append(agent.last_backups)
            if len(times) % baseline_every == 0:  # a warm-started global re-solve, same model
                t0 = time.perf_counter()
                planning.value_iteration(agent.arrays, gamma=config.gamma, tol=1e-6,
                                         value0=agent.value)
                baseline.append(time.perf_counter() - t0)
        s = s2
        if terminated or truncated:
            obs, info = env.reset()
            s = adapter.state(obs, info)
    t = np.array(times) * 1e3
    med, p95 = np.median(t), np.percentile(t, 95)
    print(f"{len(t):,} pairs became known; replanning per pair: median {med * 1e3:.1f} us, "
          f"95th percentile {p95 * 1e3:.1f} us, max {t.max():.1f} ms; backups per pair: median "
          f"{np.median(backups):.0f}, 95th percentile {np.percentile(backups, 95):.0f}, "
          f"max {max(backups):,}")
    verdict = "meets" if med <= 10.0 else "misses"
    print(f"median {med:.4f} ms ({verdict} the target of <= 10 ms)")
    if baseline:
        b = np.array(baseline) * 1e3
        print(f"baseline, warm-started global topological re-solve of the same model "
              f"({len(b)} samples): median {np.median(b):.1f} ms -> local replanning is "
              f"{np.median(b) / med:,.0f}x faster at the median")


class _Recording:
    """Passes calls through to an env and records the reset seeds and actions it was given."""

    def __init__(self, env) -> None:
        self.env, self.calls = env, []

    def reset(self, seed=None, options=None):
        self.calls.append(("reset", seed))
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self.calls.append(("step", action))
        return self.env.step(action)

    def __getattr__(self, name):
        return getattr(self.env, name)


def learning_rate(env_id: str, steps: int, seed: int) -> tuple[float, int, int, list]:
    """Steps per second of a fresh R-MAX agent learning for `steps` steps:
    (rate, episodes, known, the env calls it made)."""
    env = _Recording(gym.make(env_id))
    adapter = make_adapter(env.env)
    agent = RMaxAgent(adapter.n_states, adapter.n_actions, RMaxConfig())
    rng = np.random.default_rng(seed)
    done_steps, episodes = 0, 0
    t0 = time.perf_counter()
    while done_steps < steps:
        done_steps += run_episode(env, agent, adapter, rng).steps
        episodes += 1
    return done_steps / (time.perf_counter() - t0), episodes, agent.n_known, env.calls


def env_rate(env_id, calls: list) -> float:
    """Steps per second of the env alone (an id, or an env), replaying a learning run's resets
    (with their seeds) and actions: the same env work the learning loop did, without the agent."""
    env = gym.make(env_id) if isinstance(env_id, str) else env_id
    steps = sum(1 for kind, _ in calls if kind == "step")
    t0 = time.perf_counter()
    for kind, arg in calls:
        if kind == "step":
            env.step(arg)
        else:
            env.reset(seed=arg)
    return steps / (time.perf_counter() - t0)


def episodes_rate(env_id: str, steps: int, seed: int, repeats: int) -> None:
    """R-MAX learning's steps/s beside the env alone's, measured in turn `repeats` times.

    Absolute rates move threefold with the machine's load; a learning run and an env run
    back to back see about the same load, so their ratio (learning / env alone) is the measure:
    the median of the per-repeat ratios, with the medians of the rates beside it.
    """
    learn, raw, ratios = [], [], []
    for _ in range(repeats):  # one seed: every repeat does the same work, only the machine varies
        rate, episodes, known, calls = learning_rate(env_id, steps, seed)
        learn.append(rate)
        raw.append(env_rate(env_id, calls))
        ratios.append(learn[-1] / raw[-1])
    lm, em, rm = np.median(learn), np.median(raw), np.median(ratios)
    print(f"{env_id:26s} R-MAX learning {lm:9,.0f} steps/s, env alone {em:9,.0f} steps/s -> "
          f"ratio learning / env alone {rm:.3f} (median of {repeats}; range {min(ratios):.3f}-"
          f"{max(ratios):.3f}); R-MAX costs {1e6 / lm - 1e6 / em:.1f} us a step "
          f"({steps:,} steps a run, last run {episodes} episodes, {known:,} pairs known)")


def session_learning(path: str, steps: int, compiled: bool) -> tuple[float, list]:
    """Steps per second of R-MAX learning a scenario's target as the experiments run it (a
    RunSession: driver, events, the no-transfer agent), with or without compiled steps; and the
    env calls it made (resets with their seeds, actions), from its events."""
    from seapot.events import EventBus
    from seapot.run.session import start_run
    from seapot.scenario import load_scenario

    bus = EventBus()
    session = start_run(load_scenario(path), "rmax", None, run=0, bus=bus)
    session.compiled = compiled
    calls: list = [("reset", session.driver.seed)]  # later resets continue the env's generator

    def record(e) -> None:
        if e.kind == "step":
            calls.append(("step", e.action))
        elif e.kind == "episode_end":
            calls.append(("reset", None))

    bus.subscribe(record)
    done = 0
    t0 = time.perf_counter()
    while done < steps:
        done += session.run_episode()[1]
    rate = done / (time.perf_counter() - t0)
    return rate, calls[:-1]  # the run ended with an episode: no reset after it


def session_rates(path: str, steps: int, repeats: int) -> None:
    """R-MAX learning in a RunSession, Python steps and compiled steps, beside the env alone
    replaying the same resets and actions; the medians of per-repeat ratios."""
    from seapot.scenario import load_scenario

    rows = {False: [], True: []}
    for _ in range(repeats):
        for compiled in (False, True):
            rate, calls = session_learning(path, steps, compiled)
            rows[compiled].append((rate, env_rate(load_scenario(path).make_env(), calls)))
    for compiled in (False, True):
        ratios = [r / e for r, e in rows[compiled]]
        print(f"{path:52s} {'compiled steps' if compiled else 'Python steps  '}: "
              f"{np.median([r for r, _ in rows[compiled]]):9,.0f} steps/s, env alone "
              f"{np.median([e for _, e in rows[compiled]]):9,.0f} steps/s -> ratio {np.median(ratios):.3f} "
              f"(median of {repeats}; range {min(ratios):.3f}-{max(ratios):.3f})")
    py = np.median([r for r, _ in rows[False]])
    co = np.median([r for r, _ in rows[True]])
    print(f"{'':52s} compiled / Python steps: {co / py:.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="voxelhome/Minecraft-v0", help="the house to plan in")
    parser.add_argument("--tol", type=float, default=1e-6)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--replan-steps", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=100_000, help="steps for the episode rates")
    parser.add_argument("--rate-repeats", type=int, default=5,
                        help="learning / env-alone measurements per house (their median is printed)")
    parser.add_argument("--only", choices=["solve", "replan", "rates"], default=None,
                        help="run one part only")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    # compile / load every kernel once, outside the timings
    warm = RMaxAgent(10, 2)
    for s in range(9):
        warm.observe(s, 0, -1.0, s + 1, False)
    warm.act(0, np.random.default_rng(0))
    if args.only in (None, "solve"):
        full_solve(args.env, args.tol, args.repeats)
    if args.only in (None, "replan"):
        replanning(args.env, args.replan_steps, args.seed, baseline_every=1000)
    if args.only in (None, "rates"):
        print("\n== whole R-MAX episodes: learning against the env alone, in the same run")
        for env_id in ("voxelhome/Household-v0", args.env):
            episodes_rate(env_id, args.steps, args.seed, args.rate_repeats)
        print("\n== R-MAX learning a scenario's target as the experiments run it (seapot.run.compiled)")
        for path in ("benchmarks/scenarios/household_pick_and_place.toml",
                     "benchmarks/scenarios/minecraft_pick_and_place.toml"):
            session_learning(path, 2000, True)  # its kernels, outside the timings
            session_rates(path, args.steps, args.rate_repeats)


if __name__ == "__main__":
    main()
