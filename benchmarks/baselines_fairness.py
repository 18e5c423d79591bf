"""The fair-baselines measurements of issue 12 (part A) on the household with a sofa.

The claim-4 target: the household pick-and-place task with a sofa across the living room
(cells (0, 7), (1, 7), (2, 7)). Each setting is one method with some parameters, run `--runs`
times for `--episodes` episodes on the shared random stream "household/sofa" (so settings see
the same start states and slips run by run). Printed per setting, as a Markdown table: the
average reward per episode, the first-5 and last-10 means and the success rate, each as a
mean over runs with its standard error.

Run: python benchmarks/baselines_fairness.py [--runs 10] [--episodes 100] [--workers 2]
     [--out DIR] [--only q0|upsilon|lambda|all]
"""

from __future__ import annotations

import argparse
import subprocess

import numpy as np

SOFA = {"name": "household-sofa", "world": {"house": "household"}, "task": {"kind": "pick_and_place"},
        "target": {"add": [[0, 7], [1, 7], [2, 7]], "block": "sofa"}, "agent": {"seed": 0}}
SOFA_NAV = {**SOFA, "name": "household-sofa-nav",
            "task": {"kind": "navigate", "goals": ["kitchen", "bedroom", "living_room", "study"]}}

# table name -> [(row label, method, params)]
SETTINGS = {
    "q0": [
        ("ppr, q0 = 0", "ppr", {"q0": 0.0}),
        ("ppr, q0 = rule (-20)", "ppr", {}),
        ("rs, q0 = 0", "rs", {"q0": 0.0}),
        ("rs, q0 = rule (-20)", "rs", {}),
        ("rs with lambda = 0.9, q0 = 0", "rs", {"lam": 0.9, "q0": 0.0}),
        ("rs with lambda = 0.9, q0 = rule (-20)", "rs", {"lam": 0.9}),
        ("dyna-q, q0 = 0", "dyna-q", {"q0": 0.0}),
        ("dyna-q, q0 = rule (-20)", "dyna-q", {}),
    ],
    "upsilon": [
        ("ppr, upsilon = 0.95", "ppr", {"upsilon": 0.95}),
        ("ppr, upsilon = exp(-1/H) = 0.9804 (the first rule tried)", "ppr", {"upsilon": 0.9804}),
        ("ppr, upsilon = 0.99", "ppr", {"upsilon": 0.99}),
        ("ppr, upsilon = 0.995", "ppr", {"upsilon": 0.995}),
        ("ppr, upsilon = 0.999", "ppr", {"upsilon": 0.999}),
        ("ppr, upsilon = rule (2^(-2/(H(H-1))) = 0.99944, H = 50.4)", "ppr", {}),
        ("ppr, upsilon = 0.95, q0 = 0 (the old defaults)", "ppr", {"upsilon": 0.95, "q0": 0.0}),
        ("source policy, never adapted", "source", {}),
    ],
    "lambda": [
        ("rs, lambda = 0 (one-step SARSA, default)", "rs", {}),
        ("rs, lambda = 0.2", "rs", {"lam": 0.2}),
        ("rs, lambda = 0.5", "rs", {"lam": 0.5}),
        ("rs, lambda = 0.9", "rs", {"lam": 0.9}),
        ("rs, lambda = 0.9 and q0 = 0", "rs", {"lam": 0.9, "q0": 0.0}),
        ("rs, lambda = 0 and q0 = 0 (the old defaults)", "rs", {"lam": 0.0, "q0": 0.0}),
    ],
    "lambda-navigation": [  # the same house and sofa, navigation: every task action is valid
        ("rs, lambda = 0 (default)", "rs", {}),
        ("rs, lambda = 0.5", "rs", {"lam": 0.5}),
        ("rs, lambda = 0.9", "rs", {"lam": 0.9}),
    ],
}
SCENARIO = {"lambda-navigation": SOFA_NAV}  # tables on another scenario than SOFA


def summarise(results: list[dict]) -> dict[str, tuple[float, float]]:
    """Per-run measures, then their mean and standard error over runs."""
    per_run = {
        "average": [np.mean(r["rewards"]) for r in results],
        "first 5": [np.mean(r["rewards"][:5]) for r in results],
        "last 10": [np.mean(r["rewards"][-10:]) for r in results],
        "success": [100.0 * np.mean(r["successes"]) for r in results],
    }
    return {k: (float(np.mean(v)), float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0)
            for k, v in per_run.items()}


def main() -> None:
    from seapot.run.jobs import Job
    from seapot.run.pool import run_jobs

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None, help="results folder (default: /tmp/baselines-<commit>)")
    parser.add_argument("--only", default="all", choices=["all", *SETTINGS])
    args = parser.parse_args()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    out = args.out or f"/tmp/baselines-{commit or 'nogit'}"  # stored results are keyed by job, not code
    tables = SETTINGS if args.only == "all" else {args.only: SETTINGS[args.only]}
    jobs = {(name, label): [Job.of(SCENARIO.get(name, SOFA), method, params, run=r, episodes=args.episodes,
                                   stream=SCENARIO.get(name, SOFA)["name"].replace("household-", "household/"))
                            for r in range(args.runs)]
            for name, rows in tables.items() for label, method, params in rows}
    stats = run_jobs([j for js in jobs.values() for j in js], out, workers=args.workers)
    print(f"\nhousehold/sofa, {args.runs} runs x {args.episodes} episodes, commit {commit}; "
          "mean over runs +- standard error\n")
    for name, rows in tables.items():
        print(f"### {name} ({SCENARIO.get(name, SOFA)['name']})\n")
        print("| setting | average | first 5 | last 10 | success % |")
        print("|---|---|---|---|---|")
        for label, _, _ in rows:
            s = summarise([stats.results[j.key] for j in jobs[name, label]])
            cells = " | ".join(f"{m:.1f} +- {se:.1f}" for m, se in s.values())
            print(f"| {label} | {cells} |")
        print()


if __name__ == "__main__":
    main()
