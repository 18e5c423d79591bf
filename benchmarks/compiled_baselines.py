"""Claim 4's learning baselines with their steps compiled, against the Python loop, in one process.

RS (with and without traces) and Dyna-Q learn the household target over tens of thousands of
steps a run. `seapot.run.compiled` takes the steps compiled code can take exactly
(`seapot.baselines.shaped_loop`, `seapot.baselines.dyna_loop`); switching it off here
(`applies` answering no) gives the Python loop as the baseline. Both run the same claim jobs in
alternating rounds; the script prints each arm's median time both ways, the ratio, and whether
both made the same records (they must).

    python benchmarks/compiled_baselines.py [--runs 3] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from seapot.experiments import claims
from seapot.run import compiled
from seapot.run.one_run import execute

ARMS = ("RS", "RS, traces (lambda 0.9)", "Dyna-Q")


def one_round(jobs, use_compiled: bool) -> tuple[float, list]:
    real = compiled.applies
    if not use_compiled:
        compiled.applies = lambda session: False
    try:
        t0 = time.perf_counter()
        records = [dataclasses.replace(execute(job), seconds=0.0) for job in jobs]
        return time.perf_counter() - t0, records
    finally:
        compiled.applies = real


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of each arm per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    arms = {}
    for label in ARMS:
        method = next(m for m in claims.BASELINES if m.label == label)
        arm = claims.Arm("household", claims.TARGETS["household"], method, evaluate=True)
        arms[label] = arm.jobs(claims.Options(runs=args.runs + 1))
    for jobs in arms.values():  # compile / load every kernel, build the shared artifacts, untimed
        one_round(jobs[:1], True)
        one_round(jobs[:1], False)
    same = True
    for label, jobs in arms.items():
        times = {True: [], False: []}
        for _ in range(args.rounds):
            for use in (False, True):
                seconds, records = one_round(jobs[1:], use)
                times[use].append(seconds)
                if use:
                    same &= records == python_records
                else:
                    python_records = records
        steps = sum(sum(r.steps) for r in python_records)
        ratios = [p / c for p, c in zip(times[False], times[True])]
        print(f"{label:24s} {args.runs} runs, {steps:,} steps: Python {np.median(times[False]):6.2f} s, compiled "
              f"{np.median(times[True]):5.2f} s; Python / compiled {np.median(ratios):.2f}x "
              f"(range {min(ratios):.2f}-{max(ratios):.2f})")
    print(f"medians of {args.rounds} rounds; the same records: {same}")


if __name__ == "__main__":
    main()
