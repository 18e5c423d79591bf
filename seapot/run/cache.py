"""The one artifact cache: what every run of a scenario needs, computed once.

The exact source knowledge, Bayesian policy reuse's library and the target's exact reference
(for scoring final policies) are memoised per process and, given a `cache_dir`, stored on disk
(`cache/` of an experiment's folder), keyed by what makes them (the world's blocks, the task,
the options) and by `code_fingerprint()`. The parent of a pool builds them once
(`prepare`) before handing jobs out; a worker that cannot see that folder recomputes them (they
are deterministic, so the runs come out the same). A headless run and the viewer take their
source knowledge from here too, so there is one cache, not one per object.
"""

from __future__ import annotations

import hashlib
import json
import threading
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from seapot import files
from seapot.registry import get_method
from seapot.run.jobs import Job, scenario_from
from seapot.run.knowledge import build_source_knowledge, source_parts, world_key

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
                files.atomic_write(path, lambda tmp: save(value, tmp))
            except OSError:
                pass  # a worker without the parent's disk: the value is still right
    with _memo_lock:
        _memo[key] = value
    return value


def source_knowledge(scenario, cache_dir: str | None = None, on_episode: Callable | None = None):
    """The scenario's source knowledge, shared by all its runs (and methods); `on_episode` is
    called per R-MAX source episode if it has to be learned here (a progress bar)."""
    from seapot.run.shipped import load_shipped
    from seapot.source import SourceKnowledge

    parts = source_parts(scenario)

    def build():  # what the install ships is what would be built (tests/test_shipped_knowledge.py)
        shipped = load_shipped(parts) if not scenario.source.learn_episodes else None
        return shipped if shipped is not None else build_source_knowledge(scenario, on_episode=on_episode)

    return _artifact("source", parts, cache_dir, build, lambda v, path: v.save(path), SourceKnowledge.load)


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
    parts = ["library", world_key(scenario, "source"),
             [[name, world_key(scenario_from(text), "target")] for name, text in job.library]]
    return _artifact("library", parts, cache_dir, build, save, load)


def target_reference(job: Job, cache_dir: str | None = None) -> dict[str, Any]:
    """The target's true model, start distribution and optimal policy, for exact scores."""
    from seapot.envs.contract import contract
    from seapot.mdp import solve
    from seapot.policy_evaluation import start_distribution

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

    return _artifact("target", ["target", world_key(scenario, "target")], cache_dir, build, save, load)


def score_policy(job: Job, policy: np.ndarray, cache_dir: str | None = None) -> float:
    """Expected episode return of a fixed policy in the job's target (exact)."""
    from seapot.envs.contract import contract
    from seapot.policy_evaluation import return_moments

    ref = target_reference(job, cache_dir)
    mdp = contract(job.load().make_env()).model()
    return return_moments(mdp, policy, ref["start"], int(ref["horizon"]))[0]


def prepare(jobs: Iterable[Job], cache_dir: str | None) -> None:
    """Build the shared artifacts the jobs need once, before they are handed out."""
    for job in jobs:
        method = get_method(job.method)
        if method.uses_library:
            policy_library(job, cache_dir)
        elif method.uses_source:
            source_knowledge(job.load(), cache_dir)
        if job.evaluate:
            target_reference(job, cache_dir)
