"""What an experiment leaves in its folder: raw CSV, JSON summary, one PNG per claim, report.

- `rewards.csv`: one row per (claim, env, target, method, run, episode) with the episode's
  reward, steps and success, sorted, so the same seed gives a byte-identical file.
- `summary.json`: per claim, its settings, measured numbers (means with 95% intervals) and
  verdict; claims run earlier into the same folder are kept.
- `figures/<claim>.png`: the claim's figure.
- `report.md`: each claim, its numbers, whether they support it, and the time it took.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from seapot.experiments.claims import (BASELINES, CLAIM1_METHODS, CLAIMS, CLOSURE_SIZES, DEFAULT, EXPLORERS,
                                       NO_SUBSPACE, RMAX, SEAPOT, STATES, TARGETS, TASK_METHODS, TASKS, ClaimData)

CSV_COLUMNS = ("claim", "env", "target", "method", "run", "episode", "reward", "steps", "success")


def rewards_rows(data: ClaimData) -> list[tuple]:
    rows = []
    for a in data.arms:
        for run in range(a.rewards.shape[0]):
            for ep in range(a.rewards.shape[1]):
                rows.append((data.claim.name, a.arm.env, a.arm.target.name, a.arm.method.label, run, ep,
                             f"{a.rewards[run, ep]:.10g}", int(a.steps[run, ep]), int(a.success[run, ep])))
    return rows


def write_csv(path: Path, datas: list[ClaimData]) -> None:
    """All claims' episodes, merged with rows of other claims already in the file."""
    names = {d.claim.name for d in datas}
    rows: list[tuple] = []
    if path.is_file():
        with open(path, newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header == list(CSV_COLUMNS):
                rows = [tuple(r) for r in reader if r and r[0] not in names]
    for d in datas:
        rows.extend(tuple(str(v) for v in r) for r in rewards_rows(d))
    order = {c: i for i, c in enumerate(CLAIMS)}
    rows.sort(key=lambda r: (order.get(r[0], 99), r[1], r[2], r[3], int(r[4]), int(r[5])))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    w.writerows(rows)
    write_atomically(path, buf.getvalue())


def write_atomically(path: Path, text: str) -> None:
    """Write `text` to `path` through a temporary file and a rename: an interrupted write leaves
    the old file whole, never a file cut mid-row."""
    import os

    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def claim_summary(data: ClaimData, analysis: dict[str, Any], timing: dict[str, Any]) -> dict[str, Any]:
    c, o = data.claim, data.options
    return {
        "number": c.number, "title": c.title, "claim": c.statement,
        "settings": {"runs": o.runs, "episodes": o.episodes, "seed": o.seed, "envs": list(c.envs(o)),
                     "source": o.source, "source_episodes": o.source_episodes,
                     "max_steps": {e: _limit(e, o) for e in c.envs(o)},
                     "arms": [{"env": a.arm.env, "target": a.arm.target.name,
                               "target_description": a.arm.target.description, "method": a.arm.method.label,
                               "registry_method": a.arm.method.method, "params": dict(a.arm.method.params)}
                              for a in data.arms],
                     "optimal_return": {f"{e}/{t}": v for (e, t), v in data.optimal.items()},
                     "task_difference": {f"{e}/{t}": v for (e, t), v in data.delta.items()}},
        "verdict": analysis["verdict"], "measured": analysis["summary"],
        "results": _plain(analysis), "timing": timing,
    }


def _limit(env: str, o) -> int:
    from seapot.experiments.claims import SOURCE, make_env

    from seapot.envs.contract import contract

    return int(contract(make_env(env, SOURCE, o)).max_steps)


CODE_PATHS = ("seapot", "voxelhome", "pyproject.toml")


def code_version() -> dict[str, Any]:
    """The code that ran: the git commit, whether the tree's code differs from it (and a hash of
    that diff), and the harness's fingerprint of the package sources (what run caching keys on)."""
    import hashlib
    import subprocess

    from seapot.harness import code_fingerprint

    root = Path(__file__).resolve().parents[2]
    out: dict[str, Any] = {"commit": "unknown", "modified": None, "diff": None, "fingerprint": code_fingerprint()}

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30,
                              check=True).stdout

    try:
        out["commit"] = git("rev-parse", "HEAD").strip() or "unknown"
        status = git("status", "--porcelain", "--untracked-files=all", "--", *CODE_PATHS).strip()
        out["modified"] = bool(status)
        if status:
            diff = git("diff", "HEAD", "--", *CODE_PATHS) + status
            out["diff"] = hashlib.sha1(diff.encode()).hexdigest()[:12]
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def describe_code(code: dict[str, Any]) -> str:
    """The code version in words, for the report."""
    if not isinstance(code, dict):
        return str(code)
    text = f"seapot commit {code.get('commit', 'unknown')}"
    if code.get("modified"):
        text += f", modified (diff sha1 {code.get('diff')})"
    elif code.get("modified") is False:
        text += ", unmodified"
    return text + f"; code fingerprint {code.get('fingerprint', 'unknown')}"


def read_summary(path: Path) -> dict[str, Any]:
    """The summaries already in a results folder ({} if none or unreadable)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def write_summary(path: Path, summaries: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    merged: dict[str, Any] = {}
    if path.is_file():
        try:
            merged = json.loads(path.read_text())
        except ValueError:
            merged = {}
    merged.update(summaries)
    merged = {k: merged[k] for k in sorted(merged, key=lambda k: merged[k].get("number", 99))}
    write_atomically(path, json.dumps(merged, indent=1, sort_keys=False) + "\n")
    return merged


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else round(float(x), 4)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# ---- figures -------------------------------------------------------------------------------


def _band(ax, x, runs, label, **kw):
    from seapot.experiments.stats import mean_ci

    m = runs.mean(axis=0)
    if runs.shape[0] > 1:
        cis = [mean_ci(runs[:, i]) for i in range(runs.shape[1])]
        lo, hi = np.array([c["low"] for c in cis]), np.array([c["high"] for c in cis])
        ax.fill_between(x, lo, hi, alpha=0.2, **{k: v for k, v in kw.items() if k == "color"})
    ax.plot(x, m, label=label, **kw)


def _smooth(r: np.ndarray, w: int) -> np.ndarray:
    if w <= 1 or r.shape[1] < w:
        return r
    k = np.ones(w) / w
    return np.array([np.convolve(row, k, mode="valid") for row in r])


def plot_claim(data: ClaimData, analysis: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name = data.claim.name
    envs = data.claim.envs(data.options)
    if name == "learning-improvement":
        fig, ax = plt.subplots(figsize=(7, 4))
        order = sorted(envs, key=lambda e: STATES[e])
        methods = [m.label for m in CLAIM1_METHODS[1:]]
        width = 0.8 / len(methods)
        positive = True
        for i, lab in enumerate(methods):
            vals = [analysis["per_env"][e]["improvement"][lab] for e in order]
            m = np.array([v["mean"] for v in vals])
            positive = positive and bool((m > 0).all())
            err = np.array([[v["mean"] - v["low"] for v in vals], [v["high"] - v["mean"] for v in vals]])
            ax.bar(np.arange(len(order)) + (i - (len(methods) - 1) / 2) * width, m, width, yerr=err, capsize=3,
                   label=lab, color=f"C{i}")
        ax.set_xticks(range(len(order)), [f"{e}\n{STATES[e]:,} states" for e in order])
        ax.set_ylabel("learning improvement\n(no-transfer / method's accumulated reward)")
        if positive:
            ax.set_yscale("log")
        ax.legend(fontsize=7)
        ax.set_title("Claim 1: learning improvement (95% CI)")
    elif name in ("jump-start", "exploration", "baselines", "ablation"):
        fig, axes = plt.subplots(1, len(envs), figsize=(5.5 * len(envs), 4), squeeze=False)
        main = [SEAPOT.label, DEFAULT.label, NO_SUBSPACE.label]
        labels = {"jump-start": [m.label for m in CLAIM1_METHODS], "exploration": [m.label for m in EXPLORERS],
                  "baselines": [m.label for m in BASELINES],
                  "ablation": main + [lab + " (source learned by R-MAX)" for lab in main[:2]]}[name]
        for ax, env in zip(axes[0], envs):
            for i, lab in enumerate(labels):
                a = data.get(env, lab, TARGETS[env].name)
                r = a.rewards[:, : min(20, a.rewards.shape[1])] if name == "jump-start" else _smooth(a.rewards, 5)
                x = np.arange(r.shape[1]) + (1 if name == "jump-start" else min(5, a.rewards.shape[1]))
                _band(ax, x, r, lab, color=f"C{i}")
            opt = data.optimal[(env, TARGETS[env].name)]
            ax.axhline(opt, color="k", ls="--", lw=1, label="optimal (exact)")
            ax.set_yscale("symlog", linthresh=100)
            ax.set_xlabel("episode" if name == "jump-start" else "episode (5-episode moving average)")
            ax.set_ylabel("reward per episode")
            ax.set_title(f"{env} ({TARGETS[env].name} moved)")
            ax.legend(fontsize=7)
        fig.suptitle({"jump-start": "Claim 2: jump start (first 20 episodes, mean and 95% CI)",
                      "exploration": "Claim 3: exploration strategies after a change",
                      "baselines": "Claim 4: SEAPoT against the policy reuse baselines",
                      "ablation": "Ablation: SEAPoT as in the paper, each extension alone, the default"}[name])
    elif name == "closure-size":
        fig, axes = plt.subplots(1, len(envs), figsize=(5.5 * len(envs), 4), squeeze=False)
        for ax, env in zip(axes[0], envs):
            regret = analysis["per_env"][env]["regret"]
            for i, base in enumerate((SEAPOT.label, DEFAULT.label)):
                vals = [regret[f"{base}, n = {n}"] for n in CLOSURE_SIZES]
                m = np.array([v["mean"] for v in vals])
                err = np.array([[v["mean"] - v["low"] for v in vals], [v["high"] - v["mean"] for v in vals]])
                ax.errorbar(CLOSURE_SIZES, m, yerr=err, capsize=3, marker="o", label=base, color=f"C{i}")
            ax.set_yscale("symlog", linthresh=100)
            ax.set_xticks(CLOSURE_SIZES)
            ax.set_xlabel("n (closure step size)")
            ax.set_ylabel(f"regret over {data.options.episodes} episodes")
            ax.set_title(f"{env} ({TARGETS[env].name} moved)")
            ax.legend(fontsize=8)
        fig.suptitle("Regret as a function of n (mean and 95% CI)")
    else:  # task-difference
        env = envs[0]
        fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
        _plot_spikes(ax0, data, env)
        per = analysis["per_env"][env]
        names = sorted(per, key=lambda n: per[n]["delta"])
        x = np.arange(len(names))
        width = 0.8 / len(TASK_METHODS)
        for i, lab in enumerate(m.label for m in TASK_METHODS):
            cis = [per[n]["methods"][lab]["accumulated"] for n in names]
            m = np.array([c["mean"] for c in cis])
            err = np.array([[c["mean"] - c["low"] for c in cis], [c["high"] - c["mean"] for c in cis]])
            ax1.bar(x + (i - (len(TASK_METHODS) - 1) / 2) * width, m, width, yerr=err, capsize=2, label=lab,
                    color=f"C{i}")
        ax1.set_xticks(x, [f"{n}\nDelta={per[n]['delta']}" for n in names])
        ax1.axhline(0, color="k", lw=0.8)
        ax1.set_yscale("symlog", linthresh=100)
        ax1.set_ylabel(f"accumulated reward over {data.options.episodes} episodes")
        ax1.set_title("accumulated reward by task difference (95% CI)")
        ax1.legend(fontsize=8)
        fig.suptitle(f"Claim 5: task difference ({env})")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_spikes(ax, data: ClaimData, env: str) -> None:
    """Figure 6's view: where (enumerated state-action pairs) each target differs from T1."""
    from seapot.experiments.claims import SOURCE, make_env
    from seapot.envs.contract import contract
    from seapot.task_difference import task_difference

    src = contract(make_env(env, SOURCE, data.options)).model()
    for i, t in enumerate(sorted(TASKS, key=lambda v: data.delta[(env, v.name)])):
        d = task_difference(src, contract(make_env(env, t, data.options)).model())
        jsd = np.nan_to_num(d.jsd, nan=0.0).ravel()
        ax.plot(np.arange(jsd.size), jsd * 0.8 + i, lw=0.8, color=f"C{i + 2}")
        ax.text(jsd.size * 1.01, i, f"{t.name}\nDelta={d.delta}", va="bottom", fontsize=8)
    ax.set_xlabel("state-action pair (enumerated)")
    ax.set_yticks([])
    ax.set_title("JSD between T1 and each target, per pair")


# ---- the report ----------------------------------------------------------------------------


SOURCE_TEXT = {
    "exact": "the source world solved exactly (source learning is sunk cost, as in the paper), and the ablation "
             "has both SEAPoTs with a source learned by R-MAX",
    "learned": "learned by R-MAX in the source task (m = 1, random starts; the paper's premise of incomplete prior "
               "knowledge; its learning time is sunk cost, as in the paper)"}


def write_report(path: Path, summaries: dict[str, dict[str, Any]], csv_path: Path | None = None) -> None:
    kinds = sorted({s.get("settings", {}).get("source", "exact") for s in summaries.values()})
    source_text = " in some claims and ".join(SOURCE_TEXT.get(k, k) for k in kinds)
    lines = ["# SEAPoT: reproduction of the paper's section 7", "",
             "Written by `seapot experiment`. Each section states a claim of the paper, what was run, the "
             "measured numbers (means over runs with 95% confidence intervals) and whether they support the "
             "claim. Where the measurement disagrees with the paper, it says so: no baseline was tuned to make "
             "SEAPoT win, and every baseline runs with the defaults its module documents.", "",
             "Common settings: the paper's rewards (-1 per step, +20 on completion, -10 for an invalid pick up "
             "or put down) and 80/20 slip dynamics; source knowledge is " + source_text + "; an "
             "episode ends at the goal or at a step limit, which the paper does not state: the env's own, 10 x "
             "the house's cells (250 taxi, 1,000 household, 7,920 Minecraft-like); runs are seeded, and all "
             "methods share each run's seeds, so every comparison is paired by run: a sign test over the runs and "
             "a percentile-bootstrap interval of the mean difference, with the median and the worst run beside "
             "the mean. \"SEAPoT\" is the paper's algorithm (method `seapot-paper`, docs/paper.md); beside it run "
             "this project's default (`seapot`) and the default without sub-spaces (`no_subspace`: the target "
             "model and planning alone), whose difference is what selective exploration added. "
             "Every method acts with the task's actions (a navigation task: forward and the two turns, as SEAPoT's "
             "sub-spaces; pick-and-place: all five); the Q-learning baselines (PPR, RS, Dyna-Q) start every Q "
             "value at r_step / (1 - gamma) = -20, the value of an episode that never ends, not 0, which is "
             "optimistic under -1 a step; PPR's upsilon comes from the source policy's expected episode length H "
             "(upsilon^(H(H-1)/2) = 1/2: a whole source episode is reused without a break half the time), not the "
             "0.95 of its paper's short episodes; RS is one-step SARSA (lambda = 0): its traces, as Brys et al. "
             "use them, were measured to hurt here and are shown as a separate arm. docs/results/baselines.md "
             "measures each of these rules against the old defaults. Setups, measures and the baselines' "
             "defaults are described in docs/experiments.md of the seapot repository. Every number below comes "
             "from the one run this report names at its end.", ""]
    for s in summaries.values():
        st = s["settings"]
        t = s.get("timing", {})
        lines += [f"## Claim {s['number']}: {s['title']}", "", f"**Claim.** {s['claim']}", "",
                  f"**Setup.** {st['runs']} runs x {st['episodes']} episodes, seed {st['seed']}, environments "
                  f"{', '.join(st['envs'])}, step limit per episode: "
                  f"{', '.join(f'{e} {n:,}' for e, n in st['max_steps'].items())}. Arms:", ""]
        seen = set()
        for a in st["arms"]:
            k = (a["env"], a["target"])
            if k not in seen:
                seen.add(k)
                opt = st["optimal_return"].get(f"{a['env']}/{a['target']}")
                dl = st["task_difference"].get(f"{a['env']}/{a['target']}")
                lines.append(f"- {a['env']} / target `{a['target']}`: {a['target_description']} "
                             f"(Delta from the source {dl}; optimal expected return {opt:.1f})")
        methods = sorted({a["method"] for a in st["arms"]})
        lines += [f"- methods: {', '.join(methods)}", "",
                  f"**Measured.** {s['measured']}", ""]
        lines += list(s["results"].get("table", []))
        checks = s["results"].get("checks")
        if checks:
            for env, c in (checks.items() if isinstance(next(iter(checks.values())), dict) else [("", checks)]):
                for k, v in c.items():
                    lines.append(f"- {env + ': ' if env else ''}{k}: {'yes' if v else '**no**'}")
            lines.append("")
        verdict = s["verdict"]
        if verdict != "measured":  # a study of our own choices has nothing of the paper's to agree with
            lines += [f"**Verdict: {verdict}.**" + ("" if verdict == "supported" else
                                                    " The measurement disagrees with the paper here, in part or in whole."), ""]
        if t:
            lines += [f"Time: {t.get('seconds', 0):.0f} s wall ({t.get('ran', 0)} runs done, "
                      f"{t.get('reused', 0)} reused from earlier claims or an interrupted run).", ""]
        lines += [f"![claim {s['number']}](figures/{_figure_name(s)})", ""]
    lines += _time_section(summaries)
    if csv_path is not None and csv_path.is_file():
        import hashlib

        digest = hashlib.sha256(csv_path.read_bytes()).hexdigest()
        lines += [f"`{csv_path.name}` (every episode of every run above): sha256 {digest}. The same command with "
                  "the same seed and code writes the same bytes.", ""]
    write_atomically(path, "\n".join(lines))


def _time_section(summaries: dict[str, dict[str, Any]]) -> list[str]:
    rows = [(s["number"], name, s.get("timing", {})) for name, s in summaries.items()]
    total = sum(t.get("seconds", 0.0) for _, _, t in rows)
    where = next((t["where"] for _, _, t in rows if t.get("where")), "")
    lines = ["## Time", "", f"Wall time per claim ({where}); a claim whose runs an earlier claim already made "
             "(claim 2 reuses claim 1's) only analyses them.", "",
             "| claim | wall s | runs done | runs reused | summed run time s |", "|---|---|---|---|---|"]
    for number, name, t in rows:
        lines.append(f"| {number} {name} | {t.get('seconds', 0):.0f} | {t.get('ran', 0)} | {t.get('reused', 0)} | "
                     f"{t.get('compute_seconds', 0):.0f} |")
    codes = {json.dumps(t.get("code", "unknown"), sort_keys=True) for _, _, t in rows}
    loads = [t["load"] for _, _, t in rows if t.get("load")]
    lines += ["", f"Total: {total:.0f} s ({total / 60:.1f} min)"
              + (f"; load average (1 min) {min(loads):.2f}-{max(loads):.2f} at the claims' starts" if loads else "")
              + ". Code: " + "; ".join(describe_code(json.loads(c)) for c in sorted(codes))
              + ("" if len(codes) == 1 else " (**the claims ran on different code**)") + ".", ""]
    return lines


def _figure_name(s: dict[str, Any]) -> str:
    for name, c in CLAIMS.items():
        if c.number == s["number"]:
            return f"claim{c.number}-{name}.png"
    return "figure.png"


def figure_path(out_dir: Path, data: ClaimData) -> Path:
    return out_dir / "figures" / f"claim{data.claim.number}-{data.claim.name}.png"
