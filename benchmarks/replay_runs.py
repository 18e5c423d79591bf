"""Replay runs of a finished `seapot experiment all` under cProfile: for each job picked, its
function calls, its time, and whether the replay equals the stored run in every recorded field.

Function calls do not move with the machine's load, so they compare two commits on a shared
machine (run this script from each checkout); the times are for an idle one. A replay that
differs from the stored run means the code changed the run, not only its speed.

Run: python benchmarks/replay_runs.py OUT [--method seapot-paper] [--scenario household-sofa]
                                          [--runs 0] [--limit 4] [--top 0]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time
from pathlib import Path

from seapot.run.jobs import Job
from seapot.run.one_run import run_job

_VOLATILE = ("seconds", "code", "key", "job")


def stored_runs(out: Path, method: str | None, scenario: str | None, runs: set[int]):
    """(record, Job) of every stored run that matches, in file-name order."""
    for path in sorted((out / "runs").glob("*.json")):
        record = json.loads(path.read_text())
        job = dict(record["job"])
        name = json.loads(job["scenario"]).get("name")
        if (method and job["method"] != method) or (scenario and name != scenario) or job["run"] not in runs:
            continue
        job["params"] = None if job["params"] is None else tuple(tuple(p) for p in job["params"])
        job["library"] = tuple(tuple(x) for x in job["library"])
        yield record, Job(**job)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="the --out folder of a finished `seapot experiment all`")
    ap.add_argument("--method")
    ap.add_argument("--scenario", help="the scenario's name, e.g. household-sofa")
    ap.add_argument("--runs", default="0", help="comma-separated run indices")
    ap.add_argument("--limit", type=int, default=4, help="at most this many jobs")
    ap.add_argument("--top", type=int, default=0, help="also print the N functions of most own time")
    ap.add_argument("--cache", default="/tmp/seapot-replay-cache")
    args = ap.parse_args()
    runs = {int(r) for r in args.runs.split(",")}
    picked = list(stored_runs(args.out, args.method, args.scenario, runs))[:args.limit]
    if not picked:
        raise SystemExit(f"no stored run in {args.out}/runs matches")
    for record, job in picked:
        run_job(job, args.cache)  # sources, optima and compiled code first
        profile = cProfile.Profile()
        start = time.perf_counter()
        profile.enable()
        result = run_job(job, args.cache)
        profile.disable()
        seconds = time.perf_counter() - start
        same = all(result.get(k) == record.get(k) for k in set(result) | set(record) if k not in _VOLATILE)
        stats = pstats.Stats(profile)
        params = dict(job.params or ())
        print(f"{job.method} {json.loads(job.scenario)['name']} {params} run {job.run}: "
              f"{stats.total_calls:,} calls, {seconds:.2f} s under cProfile, "
              f"{'same as stored' if same else 'DIFFERS from stored'}", flush=True)
        if args.top:
            stats.sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main()
