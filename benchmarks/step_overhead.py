"""The SEAPoT family's per-step Python: one compiled observation and shared primed detectors,
against the step-by-step path, in one process.

Every step of a transfer agent feeds the target model one transition (`TargetModel.observe`)
and its pose's change detector one reading (`ChangeMonitor.watch`). The target model now does
the verdict, the counts in every task slice, the patching and the sweeping in one compiled call
(`_observe_common`), and a pose's detector is primed from the rows another run of the same
source saved. Here both are switched off for the baseline (`TargetModel._observe`, priming
afresh in every run) and the same claim jobs run in alternating rounds: the paper's SEAPoT on
the household sofa (claim 1's arm) and its random explorer at n = 6 (claim 3's costliest arm).
It prints each setting's median time, the ratio, and whether all made the same records (they must).

    python benchmarks/step_overhead.py [--runs 3] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from seapot import change, target_model
from seapot.experiments import claims
from seapot.run.one_run import execute

SETTINGS = (("step by step, primed afresh (baseline)", False, False),
            ("shared priming only", False, True),
            ("one compiled observe only", True, False),
            ("both (as shipped)", True, True))


def one_round(jobs, compiled: bool, shared: bool) -> tuple[float, list]:
    """(run time, records) of `jobs` with each mechanism on or off."""
    real_observe, real_rows = target_model.TargetModel.observe, change._primed_rows
    if not compiled:
        target_model.TargetModel.observe = target_model.TargetModel._observe
    if not shared:
        change._primed_rows = lambda source, settings: {}
    try:
        t0 = time.perf_counter()
        records = [dataclasses.replace(execute(job), seconds=0.0) for job in jobs]
        return time.perf_counter() - t0, records
    finally:
        target_model.TargetModel.observe, change._primed_rows = real_observe, real_rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs of each arm per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    random6 = next(m for m in claims.EXPLORERS if m.label == "SEAPoT, random exploration, n = 6")
    jobs = []
    for method in (claims.SEAPOT, random6):
        arm = claims.Arm("household", claims.TARGETS["household"], method, evaluate=True)
        jobs += arm.jobs(claims.Options(runs=args.runs + 1))[1:]
    for _, compiled, shared in SETTINGS:  # compile / load every kernel, outside the timings
        one_round(jobs[:1], compiled, shared)
    rows = {name: [] for name, _, _ in SETTINGS}
    records = {}
    for _ in range(args.rounds):
        for name, compiled, shared in SETTINGS:
            seconds, records[name] = one_round(jobs, compiled, shared)
            rows[name].append(seconds)
    base = SETTINGS[0][0]
    steps = sum(sum(r.steps) for r in records[base])
    for name, _, _ in SETTINGS:
        ratios = [b / t for b, t in zip(rows[base], rows[name])]
        print(f"{name:40s} {np.median(rows[name]):6.2f} s, {1e6 * np.median(rows[name]) / steps:5.1f} us a step; "
              f"baseline / this {np.median(ratios):.2f}x (range {min(ratios):.2f}-{max(ratios):.2f})")
    same = all(records[name] == records[base] for name in records)
    print(f"{len(jobs)} runs, {steps:,} steps a round, medians of {args.rounds} rounds; the same records: {same}")


if __name__ == "__main__":
    main()
