"""One method's runs in two experiment results, paired run by run.

Every arm's run r meets the same starts and slips in any two `seapot experiment` results (its
stream is named after the environment and target), so a change to a method is measured by
pairing its runs in a result before the change with those after it: the mean reward per
episode over each run (all episodes, and the last quarter), a sign test and a bootstrap
interval of the difference (`seapot.experiments.stats.paired`).

    python benchmarks/compare_rewards.py BEFORE.csv[.gz] AFTER.csv[.gz] --method "R-MAX (no transfer)"

docs/experiments.md quotes it for R-MAX's refresh when a count doubles (before: the result
committed at 9c1f2f1, `git show 9c1f2f1:docs/results/rewards.csv.gz > before.csv.gz`).
"""

from __future__ import annotations

import argparse
import csv
import gzip
import os
from collections import defaultdict

import numpy as np

from seapot.experiments.stats import paired

MAX_BYTES = 200 * 2**20  # a results file is a few MB; refuse anything far larger


def read(path: str, method: str) -> dict[tuple[str, str, str], dict[int, list[float]]]:
    """(claim, env, target) -> run -> the episode rewards of `method`, in episode order."""
    if not os.path.isfile(path):
        raise SystemExit(f"{path}: no such file")
    if os.path.getsize(path) > MAX_BYTES:
        raise SystemExit(f"{path}: larger than {MAX_BYTES // 2**20} MB, not a rewards file")
    opener = gzip.open if path.endswith(".gz") else open
    out: dict = defaultdict(lambda: defaultdict(list))
    with opener(path, "rt", newline="") as f:
        rows = csv.DictReader(f)
        need = {"claim", "env", "target", "method", "run", "episode", "reward"}
        if not need <= set(rows.fieldnames or ()):
            raise SystemExit(f"{path}: not a rewards file (needs the columns {', '.join(sorted(need))})")
        for row in rows:
            if row["method"] == method:
                out[(row["claim"], row["env"], row["target"])][int(row["run"])].append(float(row["reward"]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--method", default="R-MAX (no transfer)", help="the method's label in the results")
    args = parser.parse_args()
    before, after = read(args.before, args.method), read(args.after, args.method)
    arms = sorted(set(before) & set(after))
    if not arms:
        raise SystemExit(f"no arm of {args.method!r} is in both files")
    print(f"{args.method}: after - before, mean reward per episode, paired by run")
    print(f"{'claim / env / target':44s} {'runs':>4s}  {'before':>9s} {'after':>9s}  "
          f"{'difference [95% interval]':>30s}  ahead  p     | last quarter: difference, ahead, p")
    for arm in arms:
        runs = sorted(set(before[arm]) & set(after[arm]))
        b = np.array([before[arm][r] for r in runs])
        a = np.array([after[arm][r] for r in runs])
        if b.shape != a.shape:
            print(f"{' / '.join(arm):44s} episodes differ ({b.shape} against {a.shape}): skipped")
            continue
        q = max(1, b.shape[1] // 4)
        whole, last = paired(a.mean(axis=1), b.mean(axis=1)), paired(a[:, -q:].mean(axis=1), b[:, -q:].mean(axis=1))
        print(f"{' / '.join(arm):44s} {len(runs):4d}  {b.mean():9.1f} {a.mean():9.1f}  "
              f"{whole['mean']:+9.1f} [{whole['low']:+9.1f}, {whole['high']:+9.1f}]  "
              f"{whole['wins']:2d}/{len(runs):<2d} {whole['p']:.2g} | {last['mean']:+8.1f}, "
              f"{last['wins']}/{len(runs)}, {last['p']:.2g}")


if __name__ == "__main__":
    main()
