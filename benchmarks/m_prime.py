"""The paper's SEAPoT rebuilding M': the compiled build against the numpy path, in one process.

The paper's SEAPoT (`seapot-paper`) re-solves its sub-space MDP M' whenever a pair in it
becomes known, thousands of times a household run. `RMaxExplorer._build` makes M' under
classic optimism in one compiled call (`_bound_m_prime`); the numpy path it replaced is kept
for other optimism and is forced here for the baseline. Both run the same claim jobs (the
household sofa, claim 1's arm) in alternating rounds; the script prints each round's run time
and time in `RMaxExplorer.refresh`, the medians, the ratio, and whether both made the same
records (they must).

    python benchmarks/m_prime.py [--runs 4] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from seapot import explorers
from seapot.experiments import claims
from seapot.run.one_run import execute


def one_round(jobs, compiled: bool) -> tuple[float, float, int, list]:
    """(run time, time in refresh, refreshes, records) of `jobs`, one build or the other."""
    real_rows, real_refresh = explorers.RMaxExplorer._compiled_rows, explorers.RMaxExplorer.refresh
    spent = {"t": 0.0, "n": 0}

    def refresh(self) -> None:
        t = time.perf_counter()
        real_refresh(self)
        spent["t"] += time.perf_counter() - t
        spent["n"] += 1

    explorers.RMaxExplorer.refresh = refresh
    if not compiled:
        explorers.RMaxExplorer._compiled_rows = lambda self: False
    try:
        t0 = time.perf_counter()
        records = [dataclasses.replace(execute(job), seconds=0.0) for job in jobs]
        return time.perf_counter() - t0, spent["t"], spent["n"], records
    finally:
        explorers.RMaxExplorer._compiled_rows, explorers.RMaxExplorer.refresh = real_rows, real_refresh


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4, help="runs of the arm per round")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    arm = claims.Arm("household", claims.TARGETS["household"], claims.SEAPOT, evaluate=True)
    jobs = arm.jobs(claims.Options(runs=args.runs + 1))
    one_round(jobs[:1], True)  # compile / load every kernel, outside the timings
    one_round(jobs[:1], False)
    jobs = jobs[1:]
    rows = {True: [], False: []}
    same = True
    for _ in range(args.rounds):
        for compiled in (False, True):
            rows[compiled].append(one_round(jobs, compiled))
        same &= rows[True][-1][3] == rows[False][-1][3]
    for compiled, name in ((False, "numpy path (baseline)"), (True, "compiled build")):
        run = np.median([r[0] for r in rows[compiled]])
        ref = np.median([r[1] for r in rows[compiled]])
        n = rows[compiled][0][2]
        print(f"{name:22s} {args.runs} runs: {run:6.2f} s, refresh {ref:5.2f} s ({100 * ref / run:4.1f}%), "
              f"{n:,} refreshes, {1e6 * ref / n:5.0f} us each (medians of {args.rounds})")
    ratios = [b[0] / c[0] for b, c in zip(rows[False], rows[True])]
    print(f"runs: numpy path / compiled = {np.median(ratios):.2f}x (median of {args.rounds}; "
          f"range {min(ratios):.2f}-{max(ratios):.2f}); the same records: {same}")


if __name__ == "__main__":
    main()
