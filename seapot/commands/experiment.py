"""`seapot experiment NAME`: reproduce a claim of the paper's section 7, a study, or `all` seven.

Runs the claim's methods x environments x targets x runs (default 20) x episodes (default
100) on the machine's cores, or on a Dask cluster with `--scheduler ADDRESS`; shows a
progress bar; skips runs already in the output folder (so an interrupted experiment resumes);
and writes rewards.csv, summary.json, figures/*.png and report.md there, from each claim's own
files in claims/ (so a claim run again never drops another's). Prints the time each claim took.
It holds a lock on the output folder while it runs: a second experiment into the same folder is
refused. A damaged file it finds is said in one line and rebuilt.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from seapot.exceptions import ConfigError

NAME = "experiment"
HELP = "reproduce the paper's experiments (claims 1-5, studies 6-7, or all) with statistics, figures and a report"

# --quick, a smoke run: the same arms and tables in a few minutes. The Minecraft-like house's
# own limit (7,920 steps) would let its first episodes cost most of that.
QUICK = {"runs": 2, "episodes": 10, "source_episodes": 10, "env_max_steps": (("minecraft", 2000),)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from seapot.experiments.claims import CLAIMS

    parser.add_argument("name", help=f"which claim or study: {', '.join(CLAIMS)}; all (1-7: the report), "
                                     f"claims (the paper's, 1-5) or studies (the ablation and the regret by n)")
    parser.add_argument("--runs", type=int, default=None, help="runs per arm (default 20, the paper's)")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per run (default 100, the paper's)")
    parser.add_argument("--envs", default=None,
                        help="comma-separated environments (taxi, household, minecraft, taxi-nav); "
                             "default: each claim's own, as in the paper")
    parser.add_argument("--out", default="results", help="output folder (default ./results)")
    parser.add_argument("--quick", action="store_true",
                        help=f"a smoke run: {QUICK['runs']} runs x {QUICK['episodes']} episodes "
                             "(unless --runs/--episodes say otherwise), the Minecraft-like house "
                             f"at {dict(QUICK['env_max_steps'])['minecraft']:,} steps an episode")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    parser.add_argument("--source", choices=("exact", "learned"), default="exact",
                        help="source knowledge: the source world solved (default) or learned by R-MAX")
    parser.add_argument("--source-episodes", type=int, default=None,
                        help="R-MAX episodes that learn each source task (default: each env's own, "
                             f"seapot.experiments.claims.SOURCE_EPISODES; --quick: {QUICK['source_episodes']})")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="per-episode step limit (default: the env's own, 10 x the house's cells)")
    parser.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    parser.add_argument("--scheduler", default=None,
                        help="run on an existing Dask cluster at this address (tcp://host:8786); "
                             "needs the 'cluster' extra")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from seapot.experiments.claims import CLAIMS, Options, get_claim
    from seapot.run.store import lock_folder

    if args.name == "all":
        names = list(CLAIMS)
    elif args.name == "claims":
        names = [n for n, c in CLAIMS.items() if not c.study]
    elif args.name == "studies":
        names = [n for n, c in CLAIMS.items() if c.study]
    else:
        names = [get_claim(args.name).name]
    runs = args.runs if args.runs is not None else (QUICK["runs"] if args.quick else 20)
    episodes = args.episodes if args.episodes is not None else (QUICK["episodes"] if args.quick else 100)
    if runs < 1 or episodes < 1:
        raise ConfigError(f"--runs and --episodes must be at least 1, got {runs} and {episodes}")
    source_episodes = args.source_episodes if args.source_episodes is not None else (
        QUICK["source_episodes"] if args.quick else None)
    if source_episodes is not None and source_episodes < 1:
        raise ConfigError(f"--source-episodes must be at least 1, got {source_episodes}")
    if args.max_steps is not None and args.max_steps < 1:
        raise ConfigError(f"--max-steps must be at least 1, got {args.max_steps}")
    envs = tuple(e.strip() for e in args.envs.split(",") if e.strip()) if args.envs else None
    opt = Options(runs=runs, episodes=episodes, envs=envs, seed=args.seed, max_steps=args.max_steps,
                  source=args.source, source_episodes=source_episodes,
                  env_max_steps=QUICK["env_max_steps"] if args.quick else ())
    for name in names:
        CLAIMS[name].envs(opt)  # unknown environments fail before anything runs
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with lock_folder(out, "seapot experiment"):
        return _run_locked(args, names, opt, out)


def _say(line: str) -> None:
    print(f"seapot experiment: {line}", file=sys.stderr, flush=True)


def _run_locked(args: argparse.Namespace, names: list[str], opt, out: Path) -> int:
    from seapot.experiments import report
    from seapot.experiments.claims import CLAIMS, collect
    from seapot.run.pool import default_workers, make_pool, run_jobs

    report.remove_temporaries(out)
    report.check_combined(out, _say)
    records = report.read_claims(out, _say)
    earlier = report.read_summary(out / "summary.json")  # the timing of a claim whose record is damaged
    todo = [(name, opt) for name in names]
    for name, rec in records.items():  # claims kept with damaged rows: made again from their stored runs
        if rec.csv is None:
            json_path, csv_path = report.claim_paths(out, name)
            if name in names:
                _say(f"{csv_path}: {rec.problem}; claim {name} is made again now")
            elif rec.options is None:
                _say(f"{csv_path}: {rec.problem}; claim {name} (from an older seapot's files) is left out until "
                     f"`seapot experiment {name}` runs it again")
            else:
                _say(f"{csv_path}: {rec.problem}; rebuilding claim {name} from its stored runs")
                todo.append((name, rec.options))
    workers = args.workers or default_workers()
    where = f" on the Dask cluster at {args.scheduler}" if args.scheduler else f" on {workers} local process(es)"
    pool = make_pool(workers) if args.scheduler is None and workers > 1 else None
    t_all = time.perf_counter()
    code = report.code_version()
    try:
        for name, claim_opt in todo:
            claim = CLAIMS[name]
            t0 = time.perf_counter()
            load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
            stats = run_jobs(claim.jobs(claim_opt), out, workers=workers, scheduler=args.scheduler,
                             progress=not args.no_progress, desc=f"claim {claim.number} {name}", executor=pool)
            data = collect(claim, claim_opt, stats.results, str(out / "cache"))
            analysis = claim.analyse(data)
            report.plot_claim(data, analysis, report.figure_path(out, data))
            seconds = time.perf_counter() - t0
            timing = {"seconds": round(seconds, 1), "ran": stats.ran, "reused": stats.reused,
                      "compute_seconds": round(stats.compute_seconds, 1), "where": where.strip(), "code": code,
                      "load": None if load is None else round(load, 2)}
            before = (records[name].summary if name in records else earlier.get(name, {})).get("timing")
            if stats.ran == 0 and isinstance(before, dict) and before.get("ran", 0) > 0:
                timing = before  # a report rewritten from stored runs keeps the time they took
            records[name] = report.write_claim(out, data, report.claim_summary(data, analysis, timing), claim_opt)
            print(f"claim {claim.number} {name}: {seconds:.1f} s ({stats.ran} runs done, {stats.reused} reused) "
                  f"- {analysis['verdict']}", flush=True)
    finally:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
    total = time.perf_counter() - t_all
    report.write_combined(out, records)
    print(f"total {total:.1f} s{where}; results in {out}/ (report.md, summary.json, rewards.csv, figures/)")
    return 0
