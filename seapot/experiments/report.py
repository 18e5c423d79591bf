"""What an experiment leaves in its folder: raw CSV, JSON summary, one PNG per claim, report.

- `claims/<claim>.json` and `claims/<claim>.csv`: each claim's own record (its summary, the
  options it ran with, the sha256 of its CSV) and its rows. They are what the folder keeps: a
  claim run again replaces its own two files and no other's.
- `rewards.csv`: one row per (claim, env, target, method, run, episode) with the episode's
  reward, steps and success, sorted: every claim's CSV in claim order, so the same seed gives a
  byte-identical file.
- `summary.json`: per claim, its settings, measured numbers (means with 95% intervals) and
  verdict: the claims whose rows rewards.csv holds, no more, no fewer.
- `figures/<claim>.png`: the claim's figure.
- `report.md`: each claim, its numbers, whether they support it, and the time it took.

rewards.csv, summary.json and report.md are written again from `claims/` by every run. Every
file goes through `seapot.files.atomic_write`. A damaged file (cut, not JSON, wrong columns,
rows that are not those its record names) is said in one line and rebuilt: a claim's CSV from its
stored runs, the combined files from `claims/`.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from seapot import files
from seapot.experiments.claims import (BASELINES, CLAIM1_METHODS, CLAIMS, CLOSURE_SIZES, DEFAULT, EXPLORERS,
                                       NO_SUBSPACE, RMAX, SEAPOT, STATES, TARGETS, TASK_METHODS, TASKS, ClaimData,
                                       Options)

CSV_COLUMNS = ("claim", "env", "target", "method", "run", "episode", "reward", "steps", "success")
CLAIMS_DIR = "claims"
RECORD_FORMAT = "seapot-claim-record"


def rewards_rows(data: ClaimData) -> list[tuple]:
    rows = []
    for a in data.arms:
        for run in range(a.rewards.shape[0]):
            for ep in range(a.rewards.shape[1]):
                rows.append((data.claim.name, a.arm.env, a.arm.target.name, a.arm.method.label, run, ep,
                             f"{a.rewards[run, ep]:.10g}", int(a.steps[run, ep]), int(a.success[run, ep])))
    return rows


def _row_key(r: tuple) -> tuple:
    order = {c: i for i, c in enumerate(CLAIMS)}
    return order.get(r[0], 99), r[1], r[2], r[3], int(r[4]), int(r[5])


def csv_text(rows: list[tuple]) -> str:
    """The CSV of rows (any claims'), with its header, sorted by (claim, env, target, method, run,
    episode): equal rows, equal bytes."""
    rows = sorted((tuple(str(v) for v in r) for r in rows), key=_row_key)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    w.writerows(rows)
    return buf.getvalue()


def csv_problem(text: str, claim: str | None = None) -> str | None:
    """What is wrong with a rewards CSV's text (None: nothing): cut, wrong columns, bad values."""
    if not text:
        return "empty"
    if not text.endswith("\n"):
        return "cut mid-row (no line end at the end)"
    rows = csv.reader(io.StringIO(text))
    try:
        header = next(rows)
        if tuple(header) != CSV_COLUMNS:
            return f"wrong columns ({','.join(header)[:60]})"
        for i, r in enumerate(rows, start=2):
            if len(r) != len(CSV_COLUMNS):
                return f"row {i} has {len(r)} fields, not {len(CSV_COLUMNS)}"
            if r[0] not in CLAIMS or (claim is not None and r[0] != claim):
                return f"row {i} is of claim {r[0]!r}"
            int(r[4]), int(r[5]), float(r[6]), int(r[7]), int(r[8])
    except (csv.Error, ValueError) as exc:
        return f"unreadable ({exc})"
    return None


def _csv_body(text: str) -> str:
    return text.split("\n", 1)[1]


@dataclass
class ClaimRecord:
    """A claim as its folder keeps it: its summary, the options it ran with, its CSV's text."""

    name: str
    summary: dict[str, Any]
    options: Options | None  # None: imported from an older folder's files (cannot be rebuilt)
    csv: str | None = None  # None: missing or damaged (rebuild it)
    problem: str | None = None  # what is wrong with its CSV


def claim_paths(out: Path, name: str) -> tuple[Path, Path]:
    return out / CLAIMS_DIR / f"{name}.json", out / CLAIMS_DIR / f"{name}.csv"


def write_claim(out: Path, data: ClaimData, summary: dict[str, Any], options: Options) -> ClaimRecord:
    """Keep one claim: its record first (with its CSV's sha256), then its CSV. Killed between the
    two, the record names rows the CSV does not hold, and the next run rebuilds them."""
    return _write_record(out, data.claim.name, summary, options, csv_text(rewards_rows(data)))


def _write_record(out: Path, name: str, summary: dict[str, Any], options: Options | None,
                  text: str) -> ClaimRecord:
    json_path, csv_path = claim_paths(out, name)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    record = {"format": RECORD_FORMAT, "claim": name,
              "options": None if options is None else _plain_options(options),
              "csv_sha256": hashlib.sha256(text.encode()).hexdigest(), "summary": summary}
    files.atomic_write(json_path, json.dumps(record, indent=1) + "\n")
    files.atomic_write(csv_path, text)
    return ClaimRecord(name, summary, options, text)


def _plain_options(o: Options) -> dict[str, Any]:
    d = dataclasses.asdict(o)
    d["envs"] = None if o.envs is None else list(o.envs)
    return d


def _options(d: Any) -> Options | None:
    if d is None:
        return None
    d = dict(d)
    if d.get("envs") is not None:
        d["envs"] = tuple(d["envs"])
    return Options(**d)


def read_claims(out: Path, say: Callable[[str], None] = print) -> dict[str, ClaimRecord]:
    """The claims a results folder keeps, by name, in claim order. A claim whose CSV is missing or
    damaged comes with `csv=None` and the problem (rebuild it from its stored runs); a damaged
    record is left out, and each damaged file is said in one line. A folder of an older seapot
    (rewards.csv and summary.json, no claims/) is read from those two and kept as claims/."""
    folder = out / CLAIMS_DIR
    if not folder.is_dir():
        return _import_older(out, say)
    records: dict[str, ClaimRecord] = {}
    for name in CLAIMS:
        json_path, csv_path = claim_paths(out, name)
        if not json_path.exists():
            if csv_path.exists():
                say(f"{csv_path}: rows without their record (a run killed before it wrote it?); left out")
            continue
        try:
            rec = json.loads(json_path.read_text())
            if not (isinstance(rec, dict) and rec.get("format") == RECORD_FORMAT and rec.get("claim") == name
                    and isinstance(rec.get("summary"), dict) and isinstance(rec.get("csv_sha256"), str)):
                raise ValueError("not a claim record")
            options = _options(rec.get("options"))
        except (OSError, ValueError, TypeError) as exc:
            say(f"{json_path}: damaged ({type(exc).__name__}: {str(exc)[:80]}); claim {name} is left out of "
                f"rewards.csv and summary.json until `seapot experiment {name}` runs it again (its stored runs "
                f"are reused)")
            continue
        try:
            text = csv_path.read_text()
        except FileNotFoundError:
            text, problem = None, "missing"
        except (OSError, ValueError) as exc:
            text, problem = None, f"unreadable ({type(exc).__name__})"
        else:
            problem = csv_problem(text, name)
            if problem is None and hashlib.sha256(text.encode()).hexdigest() != rec["csv_sha256"]:
                problem = "not the rows its record names"
            if problem is not None:
                text = None
        records[name] = ClaimRecord(name, rec["summary"], options, text, problem)
    return records


def _import_older(out: Path, say: Callable[[str], None]) -> dict[str, ClaimRecord]:
    summary_path, csv_path = out / "summary.json", out / "rewards.csv"
    summaries = read_summary(summary_path)
    if not summaries:
        if summary_path.exists():
            say(f"{summary_path}: damaged (not a JSON object of claims); no claims of it are kept")
        return {}
    try:
        text = csv_path.read_text()
    except (OSError, ValueError):
        text = ""
    problem = csv_problem(text)
    by_claim: dict[str, list[list[str]]] = {}
    if problem is None:
        for r in list(csv.reader(io.StringIO(text)))[1:]:
            by_claim.setdefault(r[0], []).append(r)
    else:
        say(f"{csv_path}: damaged ({problem}); the claims of the older summary.json have no rows to keep")
    records = {}
    for name in CLAIMS:
        if name not in summaries:
            continue
        if not by_claim.get(name) or not isinstance(summaries[name], dict):
            say(f"{summary_path}: claim {name} has no rows in rewards.csv; left out (run it again)")
            continue
        records[name] = _write_record(out, name, summaries[name], None, csv_text(by_claim[name]))
    return records


def check_combined(out: Path, say: Callable[[str], None] = print) -> None:
    """Say in one line each if rewards.csv or summary.json is damaged (they are written again
    from claims/ at the end of the run; a folder without claims/ says it as `read_claims` reads it)."""
    csv_path, summary_path = out / "rewards.csv", out / "summary.json"
    if not (out / CLAIMS_DIR).is_dir():
        return
    if csv_path.exists():
        try:
            problem = csv_problem(csv_path.read_text())
        except (OSError, ValueError) as exc:
            problem = f"unreadable ({type(exc).__name__})"
        if problem:
            say(f"{csv_path}: damaged ({problem}); written again from {out / CLAIMS_DIR}/")
    if summary_path.exists():
        try:
            ok = isinstance(json.loads(summary_path.read_text()), dict)
        except (OSError, ValueError):
            ok = False
        if not ok:
            say(f"{summary_path}: damaged (not a JSON object); written again from {out / CLAIMS_DIR}/")


def write_combined(out: Path, records: dict[str, ClaimRecord]) -> dict[str, dict[str, Any]]:
    """rewards.csv, summary.json and report.md of the claims whose rows are kept (in claim order);
    returns the summaries."""
    kept = [records[n] for n in CLAIMS if n in records and records[n].csv is not None]
    text = "".join([",".join(CSV_COLUMNS) + "\n"] + [_csv_body(r.csv) for r in kept])
    files.atomic_write(out / "rewards.csv", text)
    summaries = {r.name: r.summary for r in kept}
    files.atomic_write(out / "summary.json", json.dumps(summaries, indent=1, sort_keys=False) + "\n")
    write_report(out / "report.md", summaries, out / "rewards.csv")
    return summaries


def remove_temporaries(out: Path) -> None:
    """Delete what killed writers left in a results folder (it must be locked)."""
    for folder in (out, out / CLAIMS_DIR, out / "figures"):
        files.remove_temporaries(folder)
    for folder in (out / "runs", out / "cache"):  # also what older seapots left there (<key>.tmp)
        files.remove_temporaries(folder, f"*{files.TEMP_SUFFIX}")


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
    that diff), and running's fingerprint of the package sources (what run caching keys on)."""
    import hashlib
    import subprocess

    from seapot.run.cache import code_fingerprint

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
    files.atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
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
        digest = hashlib.sha256(csv_path.read_bytes()).hexdigest()
        lines += [f"`{csv_path.name}` (every episode of every run above): sha256 {digest}. The same command with "
                  "the same seed and code writes the same bytes.", ""]
    files.atomic_write(path, "\n".join(lines))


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
