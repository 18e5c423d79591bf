"""Many jobs at once: in this process, a process pool over the machine's cores, or Dask.

`run_jobs` runs every job that has no stored result yet (`seapot.run.store`), longest first,
in a local process pool by default, or on an existing Dask cluster
(`scheduler="tcp://host:8786"`, or a `distributed.Client`). Only the parent writes results, so
remote workers need no shared disk; the shared artifacts are built once by the parent first
(`seapot.run.cache.prepare`).
"""

from __future__ import annotations

import dataclasses
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from seapot.exceptions import ConfigError
from seapot.run.cache import prepare
from seapot.run.jobs import Job
from seapot.run.one_run import run_job
from seapot.run.store import _read_result, _store, result_path


@dataclass
class JobStats:
    """What `run_jobs` did."""

    total: int = 0
    reused: int = 0
    ran: int = 0
    seconds: float = 0.0
    compute_seconds: float = 0.0
    results: dict[str, dict[str, Any]] = field(default_factory=dict)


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
