"""The one run harness: seeded runs of a method on a scenario, one by one or many in parallel.

A `Job` is one run of one method on one scenario: the scenario (its tables, as the loader
reads them), the method and its parameters, the run index and the number of episodes. Its
`key` is a hash of all of that, so a finished job is recognised by its result file
(`runs/<key>.json`) and never run twice: an interrupted experiment resumes where it stopped,
and claims that need the same run (claims 1 and 2 share theirs) share it.

`execute(job)` runs a job through the scenario's `RunSession`, exactly as the viewer steps it,
and returns a `RunRecord`: per-episode rewards, steps and successes, the changes detected and
the sub-spaces explored. `seapot run` executes its jobs in-process with listeners on the event
stream (its events.jsonl); `seapot experiment` hands them to `run_jobs`, which runs them in a
process pool over the machine's cores by default, or on an existing Dask cluster
(`scheduler="tcp://host:8786"`, or a `distributed.Client`). Only the parent writes results, so
remote workers need no shared disk. What every run of a scenario needs, the exact source
knowledge and Bayesian policy reuse's library, is computed once by the parent and cached in
`cache/`; a worker that cannot see that folder recomputes it (it is deterministic, so the runs
come out the same).

Seeds come from the scenario (`Scenario.seeds`): every random choice of run r comes from
`SeedSequence([seed, r, crc32(stream)])`, the same for every method, so methods are compared on
the same start states and slips where they act alike (common random numbers), and the same
seed gives byte-identical results.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from seapot.events import Event, EventBus
from seapot.exceptions import ConfigError, SeapotError
from seapot.files import TEMP_SUFFIX, atomic_write, remove_temporaries  # noqa: F401 (the harness's names)

FINAL_EPISODES = 10  # "final" measures average this many last episodes of a run (all, if fewer)
_PACKAGES = ("seapot", "voxelhome")
_NOT_RUNS = ("experiments", "commands")  # seapot's analysis and command line: they make no run
_fingerprint: str | None = None


def code_fingerprint() -> str:
    """A hash of the sources that make a run (the .py and data files of seapot and voxelhome,
    but for seapot's analysis and command line): stored runs and cached artifacts carry it, so a
    changed agent or simulator never reuses runs of the old one, while a changed report reuses
    them. It needs no git (an installed package has the same files)."""
    global _fingerprint
    if _fingerprint is None:
        import importlib.util

        h = hashlib.sha1()
        for pkg in _PACKAGES:
            spec = importlib.util.find_spec(pkg)
            root = Path(spec.origin).parent if spec and spec.origin else None
            if root is None:
                continue
            for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                               and p.suffix not in (".pyc", ".nbi", ".nbc")
                               and not (pkg == "seapot" and p.relative_to(root).parts[0] in _NOT_RUNS)):
                h.update(f"{pkg}/{path.relative_to(root).as_posix()}\0".encode())
                h.update(path.read_bytes())
        _fingerprint = h.hexdigest()[:16]
    return _fingerprint


@dataclass(frozen=True)
class Job:
    """One seeded run: `episodes` episodes of `method` on a scenario's target.

    Attributes:
        scenario: the scenario's tables as canonical JSON (what `load_scenario_dict` reads).
        method: a method of the registry.
        params: its parameters (None: the scenario's own for its method, none for others).
        run: the run index (0..runs-1).
        episodes: episodes in the run.
        stream: names the run's random stream (default: the scenario's name); runs that share
            it share start states and slips, whatever the method.
        library: BPR's extra worlds: (name, scenario JSON) whose target worlds are solved.
        evaluate: also score the agent's final policy exactly in the target.
        path: where the scenario came from (messages, and its default name).
        base_dir: where its relative paths start (a Malmo mission's; default: the current folder).
    """

    scenario: str
    method: str
    params: tuple[tuple[str, Any], ...] | None = None
    run: int = 0
    episodes: int = 1
    stream: str | None = None
    library: tuple[tuple[str, str], ...] = ()
    evaluate: bool = False
    path: str = "<string>"
    base_dir: str = ""

    @classmethod
    def of(cls, scenario_data: dict[str, Any], method: str, params: dict[str, Any] | None = None,
           **kw: Any) -> Job:
        """A job from a scenario's tables (a dict) and a method's parameters (a dict)."""
        return cls(canonical(scenario_data), method,
                   None if params is None else tuple(sorted(params.items())), **kw)

    @property
    def key(self) -> str:
        text = json.dumps(dataclasses.asdict(self), sort_keys=True, default=list)
        return hashlib.sha1(text.encode()).hexdigest()[:20]

    def load(self):
        """The job's `Scenario` (loaded once per process)."""
        return scenario_from(self.scenario, self.path, self.base_dir)

    def cost(self) -> float:
        """A rough relative cost, to start long jobs first (state count x learning from scratch)."""
        scratch = 1.0 if self.method in ("seapot", "source", "bpr", "model_transfer") else 8.0
        return float(self.load().n_states) * scratch * self.episodes


def canonical(data: Any) -> str:
    """Scenario tables as one JSON text: equal tables, equal text (and equal job keys)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)


# ---- files: every one written atomically --------------------------------------------------

@contextlib.contextmanager
def lock_folder(folder: str | os.PathLike, what: str = "seapot"):
    """Hold an exclusive lock on `folder` (flock on its `.lock`) for the `with` block.

    Raises:
        FolderBusy: another process holds it; the message names its pid.
    """
    import fcntl

    path = Path(folder) / ".lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").split()[0]
            except (OSError, IndexError):
                holder = "?"
            raise FolderBusy(f"{folder} is in use by another {what} (pid {holder}); wait for it to "
                             "finish or give another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing releases the lock (and a killed process's lock goes with it)


class FolderBusy(SeapotError):
    """Another process is writing the folder."""


_scenarios: dict[tuple[str, str, str], Any] = {}


def scenario_from(text: str, path: str = "<string>", base_dir: str = ""):
    """The `Scenario` of canonical tables (loaded once per process)."""
    from seapot.scenario import load_scenario_dict

    key = (text, path, base_dir)
    if key not in _scenarios:
        _scenarios[key] = load_scenario_dict(json.loads(text), path, base_dir or None)
    return _scenarios[key]


def remember(job: Job, scenario) -> None:
    """Let `job.load()` in this process return `scenario` (already loaded, its source cached)."""
    _scenarios[(job.scenario, job.path, job.base_dir)] = scenario


# ---- shared, cached artifacts --------------------------------------------------------------

_memo: dict[str, Any] = {}
_memo_lock = threading.Lock()


def _artifact(kind: str, parts: Any, cache_dir: str | None, build: Callable[[], Any],
              save: Callable[[Any, Path], None], load: Callable[[Path], Any]) -> Any:
    """Memoised per process, cached on disk when `cache_dir` is usable, else built."""
    parts = [parts, code_fingerprint()]  # a changed agent or simulator rebuilds what it made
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
                atomic_write(path, lambda tmp: save(value, tmp))
            except OSError:
                pass  # a worker without the parent's disk: the value is still right
    with _memo_lock:
        _memo[key] = value
    return value


def source_knowledge(job: Job, cache_dir: str | None = None):
    """The scenario's exact source knowledge, shared by all its runs (and methods)."""
    from seapot.source import SourceKnowledge

    scenario = job.load()
    parts = ["source", _world_key(scenario, "source"), scenario.seed]
    return _artifact("source", parts, cache_dir, scenario.source_knowledge, lambda v, path: v.save(path),
                     SourceKnowledge.load)


def _world_key(scenario, which: str) -> list[Any]:
    """What makes a scenario's source or target env: its world's blocks, the task, the options."""
    world = scenario.source_world if which == "source" else scenario.target_world
    voxels = hashlib.sha1(np.ascontiguousarray(world.voxels).tobytes()).hexdigest()
    return [voxels, list(world.voxels.shape), repr(world.landmarks), scenario.task, scenario.start,
            scenario.env_options, scenario.source.learn_episodes if which == "source" else None]


def _library_worlds(job: Job) -> list[tuple[str, Any]]:
    """BPR's library: (name, env) for the job's source world, then each library world."""
    scenario = job.load()
    worlds = [("source", scenario.make_source_env())]
    for name, text in job.library:
        worlds.append((name, scenario_from(text).make_env()))
    return worlds


def policy_library(job: Job, cache_dir: str | None = None):
    """BPR's library: the source world and the job's library worlds, solved and cross-scored."""
    from seapot.baselines.library import PolicyLibrary
    from seapot.envs.contract import contract

    def build():
        tasks = _library_worlds(job)
        return PolicyLibrary.build(tasks, contract(tasks[0][1]).max_steps)

    def save(lib, path):
        with open(path, "wb") as f:
            np.savez(f, names=np.array(lib.names), policies=lib.policies, mean=lib.mean, std=lib.std,
                     horizon=lib.horizon)

    def load(path):
        with np.load(path) as d:
            return PolicyLibrary(tuple(str(n) for n in d["names"]), d["policies"], d["mean"], d["std"],
                                 int(d["horizon"]))

    scenario = job.load()
    parts = ["library", _world_key(scenario, "source"),
             [[name, _world_key(scenario_from(text), "target")] for name, text in job.library]]
    return _artifact("library", parts, cache_dir, build, save, load)


def target_reference(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """The target's true model, start distribution and optimal policy, for exact scores."""
    from seapot.baselines.library import start_distribution
    from seapot.envs.contract import contract
    from seapot.mdp import solve

    scenario = job.load()

    def build():
        terms = contract(scenario.make_env())
        mdp = terms.model()
        start = start_distribution(scenario.make_env())
        return {"start": start, "optimal_policy": solve(mdp).policy, "horizon": np.array(terms.max_steps)}

    def save(value, path):
        with open(path, "wb") as f:
            np.savez(f, **value)

    def load(path):
        with np.load(path) as d:
            return {k: d[k] for k in d.files}

    return _artifact("target", ["target", _world_key(scenario, "target")], cache_dir, build, save, load)


def score_policy(job: Job, policy: np.ndarray, cache_dir: str | None = None) -> float:
    """Expected episode return of a fixed policy in the job's target (exact)."""
    from seapot.baselines.library import return_moments
    from seapot.envs.contract import contract

    ref = target_reference(job, cache_dir)
    mdp = contract(job.load().make_env()).model()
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

    return get_method(job.method).uses_source


def _uses_library(job: Job) -> bool:
    return job.method == "bpr"


# ---- one run -------------------------------------------------------------------------------


@dataclass
class RunRecord:
    """What one run of one method did (the per-episode lists have one entry per episode)."""

    method: str
    run: int
    rewards: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    changes: list[dict[str, Any]] = field(default_factory=list)  # non-active ChangeDetected
    exploration_steps: int = 0
    explores: bool = False  # the method reports sub-space exploration at all
    subspaces: int = 0
    started: dict[str, int] = field(default_factory=dict)  # sub-spaces started, by the signal that started them
    goals_outside_frontier: int = 0
    steps_outside_subspace: int = 0
    applied_events: dict[int, int] = field(default_factory=dict)  # event index -> global step applied
    waited: int = 0  # steps scripted events were held back (the agent stood on the cell)
    skipped: list[str] = field(default_factory=list)
    final_policy_return: float | None = None  # the final policy's exact expected return
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["rewards"] = [round(x, 6) for x in self.rewards]
        d["changes"] = [{**c, "cell": list(c["cell"])} for c in self.changes]
        d["applied_events"] = {str(k): v for k, v in self.applied_events.items()}
        return d


class Collector:
    """Listens to one run's event stream and fills its `RunRecord`."""

    def __init__(self, record: RunRecord, env) -> None:
        self.record, self.env = record, env.unwrapped
        self.t = 0  # steps taken in the run
        self.subspaces: dict[int, set[int]] = {}  # closure | frontier, grown
        self.signal = ""  # of the last change detected: a sub-space extracted next is its

    def __call__(self, e: Event) -> None:
        r, kind = self.record, e.kind
        if kind == "step":
            self.t += 1
        elif kind == "episode_end":
            r.rewards.append(float(e.total_reward))
            r.steps.append(int(e.step))
            r.successes.append(bool(e.success))
        elif kind == "change_detected":
            self.signal = e.signal
            if e.signal not in ("active", "again", "short"):  # not a change of the world
                x, y = (int(v) for v in self.env.state_cells(np.array([e.state]))[0])
                r.changes.append({"t": self.t + 1, "episode": e.episode, "state": int(e.state), "cell": (x, y),
                                  "signal": e.signal})
        elif kind == "subspace_extracted":
            r.explores = True
            r.subspaces += 1
            r.started[self.signal or "unknown"] = r.started.get(self.signal or "unknown", 0) + 1
            self.subspaces[e.subspace_id] = set(e.closure) | set(e.frontier)
            if not set(e.local_goals) <= set(e.frontier):
                r.goals_outside_frontier += 1
        elif kind == "exploration_step":
            r.explores = True
            r.exploration_steps += 1
            inside = self.subspaces.setdefault(e.subspace_id, set())
            if e.state not in inside:
                r.steps_outside_subspace += 1
            inside.add(e.next_state)  # ground found while exploring joins the sub-space
        elif kind == "scenario_event":
            r.applied_events[e.index] = self.t
            r.waited += e.waited
            if e.skipped:
                r.skipped.append(f"events[{e.index}]: {e.skipped}")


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


def execute(job: Job, cache_dir: str | None = None, *, scenario=None,
            listeners: Sequence[Callable[[Event], None]] = (), on_episode: Callable[[], None] | None = None
            ) -> RunRecord:
    """Run one job through its scenario's `RunSession`; returns what the run did.

    Args:
        job: the run.
        cache_dir: where shared artifacts (source knowledge, BPR's library) are cached.
        scenario: the job's scenario, already loaded (default: `job.load()`).
        listeners: more listeners on the run's event stream (e.g. an event log).
        on_episode: called after each episode (progress bars).
    """
    t0 = time.perf_counter()
    scenario = scenario if scenario is not None else job.load()
    source = None
    if _uses_library(job):
        source = policy_library(job, cache_dir)
    elif _uses_source(job):
        source = source_knowledge(job, cache_dir)
    bus = EventBus()
    params = None if job.params is None else dict(job.params)
    session = scenario.start_run(job.method, params, run=job.run, bus=bus, source=source, stream=job.stream)
    record = RunRecord(job.method, job.run)
    bus.subscribe(Collector(record, session.env))
    for listener in listeners:
        bus.subscribe(listener)
    for _ in range(job.episodes):
        session.run_episode()
        if on_episode is not None:
            on_episode()
    record.explores = record.explores or hasattr(session.agent, "exploration_steps")
    if job.evaluate:
        policy = final_policy(session.agent)
        if policy is not None:
            record.final_policy_return = score_policy(job, policy, cache_dir)
    record.seconds = time.perf_counter() - t0
    return record


def run_job(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """`execute` for a worker process: the record as plain data, with the job's key."""
    return {"key": job.key, **execute(job, cache_dir).to_dict()}


# ---- many jobs -----------------------------------------------------------------------------


@dataclass
class JobStats:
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
    """A finished job's stored result, or None (missing, unreadable, for other settings, or made
    by other code: its `code` is not this code's fingerprint)."""
    return _read_result(out_dir, job)[0]


def _read_result(out_dir: str | os.PathLike, job: Job) -> tuple[dict[str, Any] | None, str | None]:
    """(the stored result or None, what is wrong with a stored file that is damaged or None)."""
    path = result_path(out_dir, job)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as exc:
        return None, f"not readable JSON ({type(exc).__name__})"
    if not isinstance(data, dict) or data.get("key") != job.key:
        return None, "not this run's result"
    if data.get("code") != code_fingerprint():
        return None, None  # made by other code: run again, as always
    if not isinstance(data.get("rewards"), list) or len(data["rewards"]) != job.episodes:
        return None, "wrong number of episodes"
    return data, None


def _store(out_dir: str | os.PathLike, job: Job, result: dict[str, Any]) -> None:
    path = result_path(out_dir, job)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"job": dataclasses.asdict(job), **result, "code": code_fingerprint()}
    atomic_write(path, json.dumps(record, sort_keys=True))


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


def run_jobs(jobs: Sequence[Job], out_dir: str | os.PathLike, *, workers: int | None = None,
             scheduler: Any = None, progress: bool = True, desc: str = "runs",
             executor: Any = None) -> JobStats:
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
    stats = JobStats(total=len(unique))
    todo, damaged = [], []
    for job in unique:
        stored, problem = _read_result(out_dir, job)
        if stored is None:
            todo.append(job)
            if problem:
                damaged.append(f"{result_path(out_dir, job).name} ({problem})")
        else:
            stats.results[job.key] = stored
    if damaged:
        print(f"{out_dir / 'runs'}: {len(damaged)} stored run(s) damaged, running them again: "
              f"{', '.join(damaged[:3])}{', ...' if len(damaged) > 3 else ''}", file=sys.stderr, flush=True)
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
    """A process pool for `run_jobs` (spawned workers: no state inherited from the parent).

    No worker outlives the process that made the pool, however that ends (kill -9 included):
    each one watches its parent (`_watch_parent`), and once they are gone the multiprocessing
    resource tracker, whose pipe they held, ends too. On Linux a worker is also killed at once
    when the thread that started it ends: submit from a thread that lives as long as the pool."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers or default_workers(),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=_watch_parent, initargs=(os.getpid(),))


PARENT_POLL_SECONDS = 0.2


def _watch_parent(parent: int) -> None:
    """A pool worker's initializer: end this process when `parent` does."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # it ended before the line above
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, name="seapot-watch-parent", daemon=True).start()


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
