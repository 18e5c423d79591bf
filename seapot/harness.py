"""Experiment jobs and how they run: seeded, independent, in parallel, resumable.

A `Job` is one run of one method on one target task: the environment, the source world the
method's knowledge comes from, the target world it is tested in, the method and its
parameters, the run index and seed, and the number of episodes. Its `key` is a hash of all
of that, so a finished job is recognised by its result file (`runs/<key>.json`) and never run
twice: an interrupted experiment resumes where it stopped, and claims that need the same run
(claims 1 and 2 share theirs) share it.

Jobs run in a process pool over the machine's cores by default, or on an existing Dask
cluster (`scheduler="tcp://host:8786"`, or a `distributed.Client`). Only the parent writes
results, so remote workers need no shared disk. What every run of an (environment, source)
needs, the exact source knowledge and Bayesian policy reuse's library, is computed once by the
parent and cached in `cache/`; a worker that cannot see that folder recomputes it (it is
deterministic, so the runs come out the same).

Seeds: every random choice of a run comes from `SeedSequence([seed, run, env, target])`, the
same for every method, so methods are compared on the same start states and slips where they
act alike (common random numbers) and the same seed gives byte-identical results.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import threading
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from seapot.exceptions import ConfigError

Cell = tuple[int, int]


@dataclass(frozen=True)
class Variant:
    """A world: the house with furniture placed on `cells` (and `cleared` cells emptied).

    Attributes:
        name: short name (reports, seeds).
        cells: cells that get a `block` (at the agent's height).
        block: the block placed ("obstacle", "sofa", ...).
        cleared: cells whose contents are removed (walls opened up).
        description: what the change is, for the report.
    """

    name: str
    cells: tuple[Cell, ...] = ()
    block: str = "obstacle"
    cleared: tuple[Cell, ...] = ()
    description: str = ""

    def apply(self, env: Any) -> Any:
        world = env.unwrapped.world
        for x, y in self.cleared:
            world.remove(int(x), int(y))
        for x, y in self.cells:
            world.place(int(x), int(y), self.block)
        return env


@dataclass(frozen=True)
class EnvSpec:
    """An environment by Gymnasium id and keyword arguments, with a short name."""

    name: str
    env_id: str
    kwargs: tuple[tuple[str, Any], ...] = ()

    def make(self, max_steps: int | None = None, variant: Variant | None = None) -> Any:
        import gymnasium as gym

        import voxelhome  # noqa: F401  (registers the environments)

        kwargs = dict(self.kwargs)
        if max_steps is not None:
            kwargs["max_steps"] = int(max_steps)
        env = gym.make(self.env_id, **kwargs)
        return variant.apply(env) if variant is not None else env


@dataclass(frozen=True)
class MethodSpec:
    """A method of the registry with fixed parameters, under a label for tables and plots."""

    label: str
    method: str
    params: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Job:
    """One seeded run: `episodes` episodes of `method` in `target`, knowing `source`.

    Attributes:
        env: the environment.
        source: the world the method's source knowledge is solved in.
        target: the world the run happens in.
        method: method and parameters.
        run: the run index (0..runs-1).
        episodes: episodes in the run.
        max_steps: the per-episode step limit (None: the env's own, 10 x its cells).
        seed: the experiment's base seed.
        library: extra source worlds for methods that reuse a library (BPR), the source first.
        evaluate: also score the agent's final policy exactly in the target.
    """

    env: EnvSpec
    source: Variant
    target: Variant
    method: MethodSpec
    run: int
    episodes: int
    max_steps: int | None = None
    seed: int = 0
    library: tuple[Variant, ...] = ()
    evaluate: bool = False

    @property
    def key(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True, default=list)
        return hashlib.sha1(text.encode()).hexdigest()[:20]

    def seeds(self) -> tuple[int, int]:
        """(env seed, agent seed): the same for every method on this env, target and run."""
        tag = zlib.crc32(f"{self.env.name}/{self.target.name}".encode())
        env_ss, agent_ss = np.random.SeedSequence([self.seed, self.run, tag]).spawn(2)
        return int(env_ss.generate_state(1)[0]), int(agent_ss.generate_state(1)[0])

    def cost(self) -> float:
        """A rough relative cost, to start long jobs first (state count x learning from scratch)."""
        scratch = 1.0 if self.method.method in ("seapot", "source", "bpr") else 8.0
        return _size_hint(self.env) * scratch * self.episodes


def _size_hint(env: EnvSpec) -> float:
    name = env.env_id.lower()
    size = 63360.0 if "minecraft" in name else 8000.0 if "household" in name else 2000.0
    return size / 20.0 if "nav" in name else size


# ---- shared, cached artifacts --------------------------------------------------------------

_memo: dict[str, Any] = {}
_memo_lock = threading.Lock()


def _artifact(kind: str, parts: Any, cache_dir: str | None, build: Callable[[], Any],
              save: Callable[[Any, Path], None], load: Callable[[Path], Any]) -> Any:
    """Memoised per process, cached on disk when `cache_dir` is usable, else built."""
    key = f"{kind}-" + hashlib.sha1(json.dumps(parts, sort_keys=True, default=list).encode()).hexdigest()[:16]
    with _memo_lock:
        if key in _memo:
            return _memo[key]
    value = None
    path = Path(cache_dir) / f"{key}.npz" if cache_dir else None
    if path is not None and path.is_file():
        try:
            value = load(path)
        except Exception:  # a stale or foreign file: rebuild it
            value = None
    if value is None:
        value = build()
        if path is not None:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
                save(value, tmp)
                os.replace(tmp, path)
            except OSError:
                pass  # a worker without the parent's disk: the value is still right
    with _memo_lock:
        _memo[key] = value
    return value


def source_knowledge(job: Job, cache_dir: str | None = None):
    """The exact source knowledge of the job's (env, source world), shared by its runs."""
    from seapot.source import SourceKnowledge

    def build():
        env = job.env.make(job.max_steps, job.source)
        return SourceKnowledge.from_model(env, np.random.default_rng(0), metadata={"env": job.env.name})

    def save(value, path):
        value.save(path)

    parts = ["source", dataclasses.asdict(job.env), dataclasses.asdict(job.source), job.max_steps]
    return _artifact("source", parts, cache_dir, build, save, SourceKnowledge.load)


def policy_library(job: Job, cache_dir: str | None = None):
    """BPR's library: the source world and the job's library worlds, solved and cross-scored."""
    from seapot.baselines.library import PolicyLibrary

    worlds = (job.source,) + tuple(v for v in job.library if v != job.source)

    def build():
        tasks = [(v.name, job.env.make(job.max_steps, v)) for v in worlds]
        horizon = tasks[0][1].unwrapped.max_steps
        return PolicyLibrary.build(tasks, horizon)

    def save(lib, path):
        with open(path, "wb") as f:
            np.savez(f, names=np.array(lib.names), policies=lib.policies, mean=lib.mean, std=lib.std,
                     horizon=lib.horizon)

    def load(path):
        with np.load(path) as d:
            return PolicyLibrary(tuple(str(n) for n in d["names"]), d["policies"], d["mean"], d["std"],
                                 int(d["horizon"]))

    parts = ["library", dataclasses.asdict(job.env), [dataclasses.asdict(v) for v in worlds], job.max_steps]
    return _artifact("library", parts, cache_dir, build, save, load)


def target_reference(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """The target's true model, start distribution and optimal policy, for exact scores."""
    from seapot.baselines.library import start_distribution
    from seapot.mdp import TabularMDP, solve

    def build():
        env = job.env.make(job.max_steps, job.target)
        mdp = TabularMDP.from_transition_table(env.unwrapped.transition_table())
        start = start_distribution(job.env.make(job.max_steps, job.target))
        return {"start": start, "optimal_policy": solve(mdp).policy, "horizon": np.array(env.unwrapped.max_steps)}

    def save(value, path):
        with open(path, "wb") as f:
            np.savez(f, **value)

    def load(path):
        with np.load(path) as d:
            return {k: d[k] for k in d.files}

    parts = ["target", dataclasses.asdict(job.env), dataclasses.asdict(job.target), job.max_steps]
    ref = _artifact("target", parts, cache_dir, build, save, load)
    return ref


def score_policy(job: Job, policy: np.ndarray, cache_dir: str | None = None) -> float:
    """Expected episode return of a fixed policy in the job's target (exact)."""
    from seapot.baselines.library import return_moments
    from seapot.mdp import TabularMDP

    ref = target_reference(job, cache_dir)
    env = job.env.make(job.max_steps, job.target)
    mdp = TabularMDP.from_transition_table(env.unwrapped.transition_table())
    return return_moments(mdp, policy, ref["start"], int(ref["horizon"]))[0]


def prepare(jobs: Iterable[Job], cache_dir: str | None) -> None:
    """Build the shared artifacts the jobs need once, before they are handed out."""
    for job in jobs:
        if _uses_library(job):
            policy_library(job, cache_dir)
        elif _uses_source(job):
            source_knowledge(job, cache_dir)
        if job.evaluate:
            target_reference(job, cache_dir)


def _uses_source(job: Job) -> bool:
    from seapot.registry import get_method

    return get_method(job.method.method).uses_source


def _uses_library(job: Job) -> bool:
    return job.method.method == "bpr"


# ---- one job -------------------------------------------------------------------------------


def final_policy(agent: Any) -> np.ndarray | None:
    """The policy an agent has ended with, if it can say (greedy, composed or exploited)."""
    for attr in ("composed_policy", "greedy_policy"):
        if hasattr(agent, attr):
            return np.asarray(getattr(agent, attr)(), dtype=np.int64)
    learner = getattr(agent, "learner", None)
    if learner is not None and hasattr(learner, "exploit_solution"):
        return np.asarray(learner.exploit_solution().policy, dtype=np.int64)
    policy = getattr(agent, "policy", None)
    return None if policy is None else np.asarray(policy, dtype=np.int64)


def run_job(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """Run one job; returns its per-episode results (and the final policy's exact score)."""
    from seapot.driver import Driver
    from seapot.registry import make_agent

    t0 = time.perf_counter()
    env = job.env.make(job.max_steps, job.target)
    source = None
    if _uses_library(job):
        source = policy_library(job, cache_dir)
    elif _uses_source(job):
        source = source_knowledge(job, cache_dir)
    env_seed, agent_seed = job.seeds()
    agent = make_agent(job.method.method, env, source=source, rng=np.random.default_rng(agent_seed),
                       **dict(job.method.params))
    driver = Driver(env, agent, seed=env_seed)
    rewards, steps, success = [], [], []
    for _ in range(job.episodes):
        total, n, done = driver.run_episode()
        rewards.append(float(total))
        steps.append(int(n))
        success.append(bool(done))
    out: dict[str, Any] = {"key": job.key, "rewards": rewards, "steps": steps, "success": success,
                           "final_policy_return": None}
    if job.evaluate:
        policy = final_policy(agent)
        if policy is not None:
            out["final_policy_return"] = score_policy(job, policy, cache_dir)
    out["seconds"] = time.perf_counter() - t0
    return out


# ---- many jobs -----------------------------------------------------------------------------


@dataclass
class RunStats:
    """What `run_jobs` did."""

    total: int = 0
    reused: int = 0
    ran: int = 0
    seconds: float = 0.0
    compute_seconds: float = 0.0
    results: dict[str, dict[str, Any]] = field(default_factory=dict)


def result_path(out_dir: str | os.PathLike, job: Job) -> Path:
    return Path(out_dir) / "runs" / f"{job.key}.json"


def load_result(out_dir: str | os.PathLike, job: Job) -> dict[str, Any] | None:
    """A finished job's stored result, or None (missing, unreadable, or for other settings)."""
    path = result_path(out_dir, job)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if data.get("key") != job.key or len(data.get("rewards", ())) != job.episodes:
        return None
    return data


def _store(out_dir: str | os.PathLike, job: Job, result: dict[str, Any]) -> None:
    path = result_path(out_dir, job)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"job": dataclasses.asdict(job), **result}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(record, sort_keys=True))
    os.replace(tmp, path)


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def run_jobs(jobs: Sequence[Job], out_dir: str | os.PathLike, *, workers: int | None = None,
             scheduler: Any = None, progress: bool = True, desc: str = "runs",
             executor: Any = None) -> RunStats:
    """Run every job that has no stored result yet; returns all results by key.

    Args:
        jobs: the jobs (duplicates are run once).
        out_dir: the results folder (`runs/` and `cache/` live there).
        workers: processes of the local pool (default: the machine's cores); 1 runs in-process.
        scheduler: a Dask scheduler address ("tcp://host:8786") or a `distributed.Client`;
            None uses the local pool.
        progress: show a progress bar (runs done, rate, time left).
        desc: the bar's label.
        executor: an existing `concurrent.futures` executor to reuse (the local pool).
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    cache_dir = str(out_dir / "cache")
    unique = list({job.key: job for job in jobs}.values())
    stats = RunStats(total=len(unique))
    todo = []
    for job in unique:
        stored = load_result(out_dir, job)
        if stored is None:
            todo.append(job)
        else:
            stats.results[job.key] = stored
    stats.reused = len(unique) - len(todo)
    todo.sort(key=lambda j: -j.cost())  # longest first: the last job to finish is a short one
    if todo:
        prepare(todo, cache_dir)
        from tqdm import tqdm

        with tqdm(total=len(todo), desc=desc, unit="run", disable=not progress, smoothing=0.1) as bar:
            for job, result in _dispatch(todo, cache_dir, workers, scheduler, executor):
                _store(out_dir, job, result)
                stats.results[job.key] = {"job": dataclasses.asdict(job), **result}
                stats.compute_seconds += result.get("seconds", 0.0)
                stats.ran += 1
                bar.update(1)
    stats.seconds = time.perf_counter() - t0
    return stats


def _dispatch(todo: list[Job], cache_dir: str, workers: int | None, scheduler: Any, executor: Any):
    """Yield (job, result) as jobs finish, on Dask, a process pool, or in this process."""
    if scheduler is not None:
        yield from _dispatch_dask(todo, cache_dir, scheduler)
        return
    workers = workers or default_workers()
    if executor is None and (workers <= 1 or len(todo) == 1):
        for job in todo:
            yield job, run_job(job, cache_dir)
        return
    from concurrent.futures import FIRST_COMPLETED, wait

    own = executor is None
    pool = executor or make_pool(workers)
    futures = {pool.submit(run_job, job, cache_dir): job for job in todo}
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield futures[fut], fut.result()
    except BaseException:
        for fut in futures:
            fut.cancel()
        if own:
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if own:
        pool.shutdown()


def make_pool(workers: int | None = None):
    """A process pool for `run_jobs` (spawned workers: no state inherited from the parent)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers or default_workers(),
                               mp_context=multiprocessing.get_context("spawn"))


def _dispatch_dask(todo: list[Job], cache_dir: str, scheduler: Any):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ConfigError("--scheduler needs Dask distributed: pip install 'seapot[cluster]'") from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler) if own else scheduler
    except (OSError, ValueError, TimeoutError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
    try:
        futures = client.map(run_job, todo, cache_dir=cache_dir, pure=False)
        by_key = {fut.key: job for fut, job in zip(futures, todo)}
        try:
            for fut in as_completed(futures):
                yield by_key[fut.key], fut.result()
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        if own:
            client.close()
