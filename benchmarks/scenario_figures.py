"""Run scenario files over many seeds and print the figures their header comments quote.

    python benchmarks/scenario_figures.py scenarios/03_*.toml --seeds 0-19 --jobs 2 --out /tmp/figs

Each (file, seed) is run with the CLI (``seapot.cli run FILE --quick --seed S``; ``--full`` drops
``--quick``) into OUT/<scenario>/s<seed>/; a seed whose results.json already exists is not run
again unless --rerun is given, so an interrupted batch can be resumed and ``--no-run`` only
aggregates. Per file it prints, per method: the seed-level metrics (min / median / mean / max
over seeds), episodes and successes, per-run exploration steps and change signals (count, first
step, episode, signal kinds), first-episode and last-five rewards and steps; then every
[expect] check: how many seeds failed it and the measured values over the seeds (numbers, or
the per-run steps of a change_detected check).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics as st
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def parse_seeds(text: str) -> list[int]:
    seeds: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            seeds.extend(range(int(a), int(b) + 1))
        elif part:
            seeds.append(int(part))
    return seeds


def scenario_name(path: Path) -> str:
    return path.stem


def run_one(path: Path, seed: int, out: Path, full: bool, rerun: bool) -> tuple[Path, int, int]:
    d = out / scenario_name(path) / f"s{seed}"
    if (d / "results.json").exists() and (d / "results.json").stat().st_size and not rerun:
        return path, seed, 0
    d.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "seapot.cli", "run", str(path), "--seed", str(seed),
           "--out", str(d), "--no-progress"]
    if not full:
        cmd.insert(5, "--quick")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with open(d / "log", "w") as log:
        rc = subprocess.call(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    return path, seed, rc


def rng(xs, fmt="{:.0f}") -> str:
    xs = [x for x in xs if x is not None]
    if not xs:
        return "-"
    f = fmt.format
    return f"min {f(min(xs))}  median {f(st.median(xs))}  mean {f(st.mean(xs))}  max {f(max(xs))}  (n={len(xs)})"


def number(text: str):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def load(out: Path, name: str, seeds: list[int]) -> dict[int, dict]:
    results = {}
    for s in seeds:
        p = out / name / f"s{s}" / "results.json"
        if p.exists() and p.stat().st_size:
            results[s] = json.loads(p.read_text())
    return results


def figures(name: str, results: dict[int, dict]) -> str:
    lines = [f"== {name}: {len(results)} seed(s) {sorted(results) if len(results) < 5 else ''}".rstrip()]
    if not results:
        return lines[0]
    methods: dict[str, dict] = {}
    for seed, d in results.items():
        for m, md in d["methods"].items():
            e = methods.setdefault(m, {"metrics": [], "runs": []})
            e["metrics"].append((seed, md["metrics"]))
            e["runs"].extend((seed, r) for r in md["runs"])
    for m, e in methods.items():
        runs = [r for _, r in e["runs"]]
        lines.append(f"-- {m}: {len(runs)} runs")
        for k in ("success_rate", "mean_reward", "first_reward", "final_reward", "jump_start",
                  "changes_detected", "exploration_steps", "mean_steps"):
            vals = [mt.get(k) for _, mt in e["metrics"]]
            if any(v is not None for v in vals):
                lines.append(f"  seed {k:<18} {rng(vals, '{:.1f}')}")
        if any(e2 is not None for e2 in [mt.get("mean_reward") for _, mt in e["metrics"]]):
            worst = min(e["metrics"], key=lambda x: x[1].get("mean_reward") or 0)
            lines.append(f"  seed with the lowest mean reward: {worst[0]} ({worst[1].get('mean_reward')})")
        eps = [x for r in runs for x in r["successes"]]
        lines.append(f"  episodes {len(eps)}, successes {sum(eps)} ({100 * sum(eps) / max(1, len(eps)):.1f}%)"
                     f"; first episodes successful: {sum(r['successes'][0] for r in runs)} of {len(runs)}")
        steps = [s for r in runs for s in r["steps"]]
        lines.append(f"  episode steps {rng(steps)}")
        lines.append(f"  first-episode steps {rng(r['steps'][0] for r in runs)}")
        lines.append(f"  first-episode reward {rng((r['rewards'][0] for r in runs), '{:.1f}')}")
        lines.append(f"  run mean reward {rng((st.mean(r['rewards']) for r in runs), '{:.1f}')}")
        if len(runs[0]["rewards"]) >= 6:
            lines.append(f"  run last-5 reward {rng((st.mean(r['rewards'][-5:]) for r in runs), '{:.1f}')}")
        fails = [(s, i, r["steps"][i], r["rewards"][i]) for s, r in e["runs"] for i, ok in enumerate(r["successes"]) if not ok]
        if fails:
            lines.append(f"  unsuccessful episodes (seed, episode, steps, reward): {fails[:12]}{' ...' if len(fails) > 12 else ''}")
        low = [(s, i, x) for s, r in e["runs"] for i, x in enumerate(r["rewards"]) if x <= -100]
        if low and m not in ("rmax",):
            lines.append(f"  episodes with reward <= -100: {len(low)}")
        if any("exploration_steps" in r and r["exploration_steps"] is not None for r in runs):
            lines.append(f"  run exploration steps {rng(r.get('exploration_steps') for r in runs)}")
        if any(r.get("changes") for r in runs) or m == "seapot":
            lines.append(f"  run change signals {rng(len(r['changes']) for r in runs)}")
            if any("subspaces" in r for r in runs):
                lines.append(f"  run sub-spaces {rng(r.get('subspaces') for r in runs)}")
            first = [r["changes"][0] for r in runs if r["changes"]]
            lines.append(f"  first change t {rng(c['t'] for c in first)}; runs without a change: "
                         f"{sum(1 for r in runs if not r['changes'])}")
            if first:
                eps_ = {}
                for c in first:
                    eps_[c.get("episode")] = eps_.get(c.get("episode"), 0) + 1
                lines.append(f"  first change episode: {dict(sorted(eps_.items(), key=lambda x: str(x[0])))}")
            sigs: dict[str, int] = {}
            for r in runs:
                for c in r["changes"]:
                    sigs[c["signal"]] = sigs.get(c["signal"], 0) + 1
            lines.append(f"  signals {sigs}")
        if any(r.get("applied_events") for r in runs):
            lines.append(f"  applied events (first runs): {[r['applied_events'] for r in runs[:4]]}")
    checks: dict[str, list] = {}
    for seed, d in sorted(results.items()):
        for c in d["checks"]:
            checks.setdefault(c["key"] + " " + c["wanted"], []).append((seed, c))
    lines.append("-- checks")
    for key, cs in checks.items():
        failed = [s for s, c in cs if not c["ok"]]
        nums = [number(c["measured"]) for _, c in cs]
        if all(n is not None for n in nums):
            lo = min(zip(nums, [s for s, _ in cs]))
            hi = max(zip(nums, [s for s, _ in cs]))
            detail = f"{rng(nums, '{:.1f}')}; lowest seed {lo[1]}, highest seed {hi[1]}"
        elif "change_detected" in key:
            steps = [int(x) for _, c in cs for x in re.findall(r"step (\d+)", c["measured"])]
            odd = [(s, c["measured"]) for s, c in cs if not c["ok"]]
            detail = f"steps {rng(steps)}; sorted: {sorted(steps)}" + (f"; failed: {odd}" if odd else "")
        else:
            detail = f"e.g. {cs[0][1]['measured']}"
        lines.append(f"  {key}: failed in {len(failed)} of {len(cs)} seeds {failed if failed else ''}")
        lines.append(f"      {detail}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5-7")
    ap.add_argument("--out", type=Path, default=Path("/tmp/scenario_figures"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="the files' full settings, not --quick")
    ap.add_argument("--rerun", action="store_true", help="run again seeds that have results")
    ap.add_argument("--no-run", action="store_true", help="only aggregate what is in --out")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    files = [f.resolve() for f in args.files]
    if not args.no_run:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            for path, seed, rc in pool.map(lambda fs: run_one(fs[0], fs[1], args.out, args.full, args.rerun),
                                           [(f, s) for f in files for s in seeds]):
                if rc not in (0, 1):  # 1: a check failed, still results
                    print(f"{path.name} seed {seed}: exit {rc}", file=sys.stderr)
    for f in files:
        print(figures(scenario_name(f), load(args.out, scenario_name(f), seeds)))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
