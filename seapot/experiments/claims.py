"""The five claims of the paper's section 7: what each runs, and how each is measured.

Every claim is a set of arms (environment x target x method), each run `runs` times for
`episodes` episodes with the paper's rewards (-1 a step, +20 on completion, -10 for an invalid
pick up or put down) and 80/20 slip dynamics, and an analysis that turns the per-episode
rewards into the claim's numbers and a verdict. Source knowledge is exact (the source world
solved by value iteration): the paper counts source learning as sunk cost.

Targets are furniture moved onto the source policy's walkways, chosen so that the source
policy, followed blindly, really fails there (its exact expected return drops to a small
fraction of the optimum) while the target's own optimum is only a few steps worse than the
source's: the paper's setting of a small local change. The paper does not give a step limit
per episode. Here it is the env's own, 10 x the house's cells (250 taxi, 1,000 household,
7,920 Minecraft-like steps), as in the paper's Malmo setting; `max_steps` sets one limit for
every environment instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from seapot.exceptions import ConfigError
from seapot.experiments.stats import mean_ci, paired_diff_ci, ratio_ci
from seapot.harness import Job, canonical
from seapot.transfer import PAPER

Cell = tuple[int, int]

# The environments as scenarios: a built-in house and its task (random starts, as the paper's).
ENVS: dict[str, dict[str, Any]] = {
    "taxi": {"world": {"house": "taxi"}, "task": {"kind": "pick_and_place"}},
    "household": {"world": {"house": "household"}, "task": {"kind": "pick_and_place"}},
    "minecraft": {"world": {"house": "minecraft"}, "task": {"kind": "pick_and_place"}},
    "taxi-nav": {"world": {"house": "taxi"}, "task": {"kind": "navigate", "goal": "blue"}},
}


@dataclass(frozen=True)
class Variant:
    """A world: the house with furniture placed on `cells` (and `cleared` cells emptied).

    Attributes:
        name: short name (reports, seeds).
        cells: cells that get a `block` (at the agent's height).
        block: the block placed ("obstacle", "sofa", ...).
        cleared: cells whose contents are removed (walls opened up).
        description: what the change is, for the report.
    """

    name: str
    cells: tuple[Cell, ...] = ()
    block: str = "obstacle"
    cleared: tuple[Cell, ...] = ()
    description: str = ""

    def edits(self) -> dict[str, Any]:
        """The variant as a scenario's [target] (or [source]) table."""
        out: dict[str, Any] = {}
        if self.cleared:
            out["remove"] = [list(c) for c in self.cleared]
        if self.cells:
            out["add"], out["block"] = [list(c) for c in self.cells], self.block
        return out


@dataclass(frozen=True)
class MethodSpec:
    """A method of the registry with fixed parameters, under a label for tables and plots."""

    label: str
    method: str
    params: tuple[tuple[str, Any], ...] = ()


def scenario(env: str, target: Variant, opt: Options, source: Variant | None = None) -> dict[str, Any]:
    """The scenario of one environment and target: its house and task, plus the target's edits."""
    base = ENVS[env]
    limit = opt.max_steps if opt.max_steps is not None else EPISODE_LIMITS.get(env)
    task = {**base["task"], **({"max_steps": int(limit)} if limit is not None else {})}
    out = {"name": f"{env}-{target.name}", "world": dict(base["world"]), "task": task,
           "agent": {"seed": int(opt.seed)}, "target": target.edits()}
    if source is not None and source.edits():
        out["source"] = source.edits()
    return out


def make_env(env: str, world: Variant, opt: Options):
    """A fresh env of `env` whose world is `world` (the scenario's target)."""
    from seapot.harness import scenario_from

    return scenario_from(canonical(scenario(env, world, opt))).make_env()
STATES = {"taxi": 2000, "household": 8000, "minecraft": 63360, "taxi-nav": 100}

SOURCE = Variant("T1", description="the house as built (the source task)")
TARGETS = {
    "taxi": Variant("chairs", ((0, 1), (4, 1)), "obstacle",
                    description="two chairs on the walkways beside the red and blue stands"),
    "household": Variant("sofa", ((0, 7), (1, 7), (2, 7)), "sofa",
                         description="a sofa across the living room, a gap left at its east end"),
    "minecraft": Variant("sofa", ((27, 12), (28, 12), (29, 12)), "sofa",
                         description="a sofa across the east room's walkway to the bathroom door"),
}
# Bayesian policy reuse's library: the source and three other furniture placements, none of
# them the target's (the target is honestly not in the library).
LIBRARY = {
    "taxi": (Variant("L1", ((1, 1),)), Variant("L2", ((3, 1),)), Variant("L3", ((1, 0),))),
    "household": (Variant("L1", ((2, 1), (3, 1)), "sofa"), Variant("L2", ((6, 0), (6, 1)), "sofa"),
                  Variant("L3", ((5, 7), (6, 7)), "sofa")),
    "minecraft": (Variant("L1", ((3, 1), (4, 1), (5, 1)), "sofa"),
                  Variant("L2", ((2, 13), (3, 13), (4, 13)), "sofa"),
                  Variant("L3", ((27, 15), (28, 15), (29, 15)), "sofa")),
}
# Claim 5: targets of increasing difference from T1 in the taxi navigation task.
TASKS = (
    Variant("T4", ((1, 1),), description="one chair moved (closest to T1)"),
    Variant("T3", ((1, 1), (3, 1)), description="two chairs moved"),
    Variant("T2", ((4, 3), (2, 2), (0, 2), (3, 1), (1, 1)),
            cleared=((2, 0), (2, 1), (3, 3), (3, 4), (1, 3), (1, 4)),
            description="renovated: six wall cells opened, walls and furniture on five walkway cells"),
)
CONVERGENCE_TOLERANCE = 0.1  # "converged": last-10-episode mean within 10% (at least 5) of optimal
EPISODE_LIMITS: dict[str, int] = {}  # env name -> steps; others (all, now): the env's own (10 x cells)
JUMP_EPISODES = 5
FINAL_EPISODES = 10


@dataclass(frozen=True)
class Options:
    """Experiment settings shared by the claims (the paper's: 20 runs of 100 episodes)."""

    runs: int = 20
    episodes: int = 100
    envs: tuple[str, ...] | None = None  # None: each claim's own (the paper's) environments
    seed: int = 0
    max_steps: int | None = None


@dataclass(frozen=True)
class Arm:
    """One curve of a claim: a method in a target of an environment."""

    env: str
    target: Variant
    method: MethodSpec
    evaluate: bool = False
    library: tuple[Variant, ...] = ()
    source: Variant | None = None  # None: the house as built (SOURCE)

    def jobs(self, opt: Options) -> list[Job]:
        text = canonical(scenario(self.env, self.target, opt, self.source))
        library = tuple((v.name, canonical(scenario(self.env, v, opt))) for v in self.library if v != SOURCE)
        # The stream is named after the environment and target, so every method meets the same
        # starts and slips on it (and the seeds are those these experiments always had).
        return [Job(text, self.method.method, tuple(self.method.params), run, opt.episodes,
                    stream=f"{self.env}/{self.target.name}", library=library, evaluate=self.evaluate)
                for run in range(opt.runs)]


@dataclass
class ArmResult:
    arm: Arm
    rewards: np.ndarray  # (runs, episodes)
    steps: np.ndarray
    success: np.ndarray
    final_return: np.ndarray  # (runs,), NaN where not evaluated
    records: list[dict[str, Any]] = field(default_factory=list)  # each run's `RunRecord`, as stored


@dataclass
class Claim:
    """A claim: its statement, arms and analysis."""

    number: int
    name: str
    title: str
    statement: str
    default_envs: tuple[str, ...]
    arms: Callable[[tuple[str, ...]], list[Arm]]
    analyse: Callable[["ClaimData"], dict[str, Any]]
    figure: str = ""
    notes: list[str] = field(default_factory=list)
    in_all: bool = True  # run by `seapot experiment all` (the paper's section 7); else by name only

    def envs(self, opt: Options) -> tuple[str, ...]:
        envs = opt.envs or self.default_envs
        unknown = [e for e in envs if e not in ENVS]
        if unknown:
            raise ConfigError(f"unknown environment {unknown[0]!r}; environments: {', '.join(ENVS)}")
        allowed = ("taxi-nav", "taxi") if self.name == "task-difference" else tuple(TARGETS)
        wrong = [e for e in envs if e not in allowed]
        if wrong:
            raise ConfigError(f"experiment {self.name!r} has no target defined for {wrong[0]!r}; "
                              f"its environments: {', '.join(allowed)}")
        return tuple(envs)

    def all_arms(self, opt: Options) -> list[Arm]:
        return self.arms(self.envs(opt))

    def jobs(self, opt: Options) -> list[Job]:
        return [job for arm in self.all_arms(opt) for job in arm.jobs(opt)]


@dataclass
class ClaimData:
    """A claim's results, ready for analysis and plotting."""

    claim: Claim
    options: Options
    arms: list[ArmResult]
    optimal: dict[tuple[str, str], float]  # (env, target) -> optimal expected return
    delta: dict[tuple[str, str], int]  # (env, target) -> task difference from the source

    def get(self, env: str, method_label: str, target: str | None = None) -> ArmResult:
        for a in self.arms:
            if a.arm.env == env and a.arm.method.label == method_label and (target is None or a.arm.target.name == target):
                return a
        raise KeyError((env, method_label, target))


def collect(claim: Claim, opt: Options, results: dict[str, dict[str, Any]],
            cache_dir: str | None = None) -> ClaimData:
    """Gather a claim's stored results into arrays, plus optimal returns and task differences."""
    from seapot.harness import score_policy, target_reference

    arms, optimal, delta = [], {}, {}
    for arm in claim.all_arms(opt):
        jobs = arm.jobs(opt)
        recs = [results[j.key] for j in jobs]
        fin = np.array([np.nan if r.get("final_policy_return") is None else r["final_policy_return"] for r in recs])
        arms.append(ArmResult(arm, np.array([r["rewards"] for r in recs]), np.array([r["steps"] for r in recs]),
                              np.array([r["successes"] for r in recs]), fin, recs))
        key = (arm.env, arm.target.name)
        if key not in optimal:
            job = jobs[0]
            ref = target_reference(job, cache_dir)
            optimal[key] = score_policy(job, ref["optimal_policy"], cache_dir)
            delta[key] = _delta(job)
    return ClaimData(claim, opt, arms, optimal, delta)


def _delta(job: Job) -> int:
    from seapot.envs.contract import contract
    from seapot.task_difference import task_difference

    scenario = job.load()
    src = contract(scenario.make_source_env()).model()
    tgt = contract(scenario.make_env()).model()
    return task_difference(src, tgt).delta


def converged(final: dict[str, float], optimal: float) -> bool:
    """The last episodes' mean reward is within the tolerance of the optimal expected return."""
    tol = max(5.0, CONVERGENCE_TOLERANCE * abs(optimal))
    return final["mean"] >= optimal - tol


def _tolerance(optimal: float) -> float:
    return max(5.0, CONVERGENCE_TOLERANCE * abs(optimal))


# ---- claim 1 and 2: SEAPoT against learning without transfer ---------------------------------

SEAPOT = MethodSpec("SEAPoT", "seapot")
RMAX = MethodSpec("R-MAX (no transfer)", "rmax")


def _transfer_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m) for env in envs for m in (RMAX, SEAPOT)]


def _analyse_improvement(data: ClaimData) -> dict[str, Any]:
    rows, ratios = {}, []
    for env in data.claim.envs(data.options):
        no = data.get(env, RMAX.label).rewards.sum(axis=1)
        se = data.get(env, SEAPOT.label).rewards.sum(axis=1)
        r = ratio_ci(no, se)
        rows[env] = {"states": STATES[env], "accumulated_no_transfer": mean_ci(no),
                     "accumulated_seapot": mean_ci(se), "improvement": r,
                     "difference": paired_diff_ci(se, no)}
        ratios.append(r["mean"] if se.mean() < 0 else np.nan)
    order = sorted(rows, key=lambda e: STATES[e])
    vals = [rows[e]["improvement"]["mean"] for e in order]
    signs_ok = all(rows[e]["accumulated_seapot"]["mean"] < 0 for e in order)
    grows = len(vals) > 1 and all(b > a for a, b in zip(vals, vals[1:]))
    separated = len(vals) > 1 and all(rows[b]["improvement"]["low"] > rows[a]["improvement"]["high"]
                                      for a, b in zip(order, order[1:]))
    verdict = "supported" if grows and signs_ok and separated else (
        "partly supported" if grows and signs_ok else "not supported")
    text = ("Learning improvement (no-transfer accumulated reward / SEAPoT's) by state count: "
            + ", ".join(f"{e} ({STATES[e]:,} states) {rows[e]['improvement']['mean']:.2f} "
                        f"[{rows[e]['improvement']['low']:.2f}, {rows[e]['improvement']['high']:.2f}]" for e in order)
            + (". It grows with the state space" if grows else ". It does not grow monotonically with the state space")
            + ("" if separated or not grows else " (but neighbouring 95% intervals overlap)")
            + ("" if signs_ok else "; SEAPoT's accumulated reward is positive somewhere, so the ratio's sign "
               "is not meaningful there") + ". The ratio depends on the step limit: an episode that fails costs "
               "up to the limit, for either method.")
    return {"per_env": rows, "verdict": verdict, "summary": text}


def _analyse_jump(data: ClaimData) -> dict[str, Any]:
    rows, ok = {}, []
    k = min(JUMP_EPISODES, data.options.episodes)
    for env in data.claim.envs(data.options):
        no = data.get(env, RMAX.label).rewards
        se = data.get(env, SEAPOT.label).rewards
        diff = paired_diff_ci(se[:, :k].mean(axis=1), no[:, :k].mean(axis=1))
        rows[env] = {"first_episode_seapot": mean_ci(se[:, 0]), "first_episode_no_transfer": mean_ci(no[:, 0]),
                     f"first_{k}_seapot": mean_ci(se[:, :k].mean(axis=1)),
                     f"first_{k}_no_transfer": mean_ci(no[:, :k].mean(axis=1)),
                     "difference": diff, "optimal": data.optimal[(env, TARGETS[env].name)]}
        # "far above": significantly above, and at least half-way from no transfer to the optimum
        half = 0.5 * (rows[env]["optimal"] - rows[env][f"first_{k}_no_transfer"]["mean"])
        ok.append(diff["low"] > 0 and diff["mean"] >= half)
    verdict = "supported" if all(ok) else ("partly supported" if any(ok) else "not supported")
    text = "; ".join(f"{e}: SEAPoT {r[f'first_{k}_seapot']['mean']:.0f} vs no transfer "
                     f"{r[f'first_{k}_no_transfer']['mean']:.0f} per episode over the first {k} episodes "
                     f"(difference {r['difference']['mean']:.0f} [{r['difference']['low']:.0f}, "
                     f"{r['difference']['high']:.0f}], optimal {r['optimal']:.1f})" for e, r in rows.items())
    return {"per_env": rows, "verdict": verdict, "summary": text + "."}


# ---- claim 3: exploration strategies ---------------------------------------------------------

EXPLORERS = (
    MethodSpec("SEAPoT (R-MAX explorer)", "seapot", (("explorer", "rmax"),)),
    MethodSpec("SEAPoT (Q-learning explorer)", "seapot", (("explorer", "qlearning"),)),
    MethodSpec("random exploration", "seapot", (("explorer", "random"),)),
    MethodSpec("epsilon-greedy exploration (10%)", "seapot", (("explorer", "epsilon_greedy"),)),
)


def _exploration_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m, evaluate=True) for env in envs for m in EXPLORERS]


def _final_table(data: ClaimData, env: str, labels: list[str], target: str | None = None) -> dict[str, Any]:
    target = target or data.get(env, labels[0]).arm.target.name
    opt = data.optimal[(env, target)]
    k = min(FINAL_EPISODES, data.options.episodes)
    j = min(JUMP_EPISODES, data.options.episodes)
    out = {"optimal": opt, "tolerance": _tolerance(opt)}
    for label in labels:
        a = data.get(env, label, target)
        final = mean_ci(a.rewards[:, -k:].mean(axis=1))
        out[label] = {"average": mean_ci(a.rewards.mean(axis=1)), f"first_{j}": mean_ci(a.rewards[:, :j].mean(axis=1)),
                      f"last_{k}": final, "converged": converged(final, opt),
                      "final_policy_return": (mean_ci(a.final_return) if np.isfinite(a.final_return).all() else None),
                      "success_rate": float(a.success.mean())}
    return out


def _analyse_exploration(data: ClaimData) -> dict[str, Any]:
    labels = [m.label for m in EXPLORERS]
    rows, ok = {}, []
    for env in data.claim.envs(data.options):
        t = _final_table(data, env, labels)
        rows[env] = t
        ok.append(t[labels[0]]["converged"] and not t[labels[2]]["converged"] and not t[labels[3]]["converged"])
    verdict = "supported" if all(ok) else ("partly supported" if any(ok) else "not supported")
    k = min(FINAL_EPISODES, data.options.episodes)
    parts = []
    for env, t in rows.items():
        parts.append(f"{env} (optimal {t['optimal']:.1f}, tolerance {t['tolerance']:.1f}): " + ", ".join(
            f"{lab} {t[lab][f'last_{k}']['mean']:.1f} [{t[lab][f'last_{k}']['low']:.1f}, "
            f"{t[lab][f'last_{k}']['high']:.1f}] ({'converged' if t[lab]['converged'] else 'not converged'}"
            + _final_text(t[lab]) + ")" for lab in labels))
    return {"per_env": rows, "verdict": verdict,
            "summary": f"Mean reward of the last {k} episodes [95% CI]; " + "; ".join(parts) + ". The final "
                       "policy's exact expected return averages over every start and task of the target, also the "
                       "ones a run met rarely, so it can sit below the last episodes' mean."}


def _final_text(row: dict[str, Any]) -> str:
    f = row.get("final_policy_return")
    return "" if not f else f"; its final policy, exactly: {f['mean']:.1f}"


# ---- claim 4: the policy reuse baselines -----------------------------------------------------

MODEL_TRANSFER = MethodSpec("model transfer", "model_transfer")
BASELINES = (
    SEAPOT,
    MethodSpec("PPR", "ppr"),
    MethodSpec("RS", "rs"),
    MethodSpec("RS, traces (lambda 0.9)", "rs", (("lam", 0.9),)),
    MethodSpec("BPR", "bpr"),
    MethodSpec("Dyna-Q", "dyna-q"),
    MODEL_TRANSFER,
    RMAX,
)
# Not in the paper: the source has the target's obstacle and the target is the house as built,
# so the change is a shortcut that only exploration can find (model transfer never tries a pair
# its source model calls blocked).
REMOVED = {env: Variant(f"{v.name}-removed", description=f"the source has {v.description}; the target is the "
                        f"house as built: the obstacle is taken away, a shortcut")
           for env, v in TARGETS.items()}


def _baseline_arms(envs: tuple[str, ...]) -> list[Arm]:
    return ([Arm(env, TARGETS[env], m, evaluate=True, library=LIBRARY[env] if m.method == "bpr" else ())
             for env in envs for m in BASELINES]
            + [Arm(env, REMOVED[env], m, evaluate=True, source=TARGETS[env])
               for env in envs for m in (SEAPOT, MODEL_TRANSFER)])


def _against_model_transfer(data: ClaimData, env: str) -> dict[str, Any]:
    """SEAPoT minus model transfer (average reward, paired by run) where the obstacle appears
    and where it is taken away."""
    out = {}
    for case, target in (("obstacle added", TARGETS[env].name), ("obstacle taken away", REMOVED[env].name)):
        se = data.get(env, SEAPOT.label, target).rewards.mean(axis=1)
        mt = data.get(env, MODEL_TRANSFER.label, target).rewards.mean(axis=1)
        out[case] = {"seapot": mean_ci(se), "model_transfer": mean_ci(mt), "difference": paired_diff_ci(se, mt),
                     "optimal": data.optimal[(env, target)],
                     "table": _final_table(data, env, [SEAPOT.label, MODEL_TRANSFER.label], target)}
    return out


def _analyse_baselines(data: ClaimData) -> dict[str, Any]:
    labels = [m.label for m in BASELINES]
    j = min(JUMP_EPISODES, data.options.episodes)
    rows, checks = {}, {}
    for env in data.claim.envs(data.options):
        t = _final_table(data, env, labels, TARGETS[env].name)
        t["against model transfer"] = _against_model_transfer(data, env)
        se = data.get(env, SEAPOT.label).rewards
        for other in ("PPR", "RS"):
            t[f"SEAPoT minus {other} (average)"] = paired_diff_ci(se.mean(axis=1), data.get(env, other).rewards.mean(axis=1))
        t["SEAPoT minus RS (first episodes)"] = paired_diff_ci(se[:, :j].mean(axis=1),
                                                               data.get(env, "RS").rewards[:, :j].mean(axis=1))
        rows[env] = t
        checks[env] = {
            "SEAPoT's average reward beats PPR's": t["SEAPoT minus PPR (average)"]["low"] > 0,
            "SEAPoT's average reward beats RS's": t["SEAPoT minus RS (average)"]["low"] > 0,
            "RS converges to a similar policy": t["RS"]["converged"],
            "RS loses the jump start": t["SEAPoT minus RS (first episodes)"]["low"] > 0,
            "BPR does not converge (target not in its library)": not t["BPR"]["converged"],
            "Dyna-Q does not converge within the episodes": not t["Dyna-Q"]["converged"],
        }
    flat = [v for c in checks.values() for v in c.values()]
    verdict = "supported" if all(flat) else ("partly supported" if any(flat) else "not supported")
    k = min(FINAL_EPISODES, data.options.episodes)
    parts = []
    for env, t in rows.items():
        parts.append(f"{env}: average reward " + ", ".join(f"{lab} {t[lab]['average']['mean']:.1f}" for lab in labels)
                     + f"; last {k} episodes " + ", ".join(f"{lab} {t[lab][f'last_{k}']['mean']:.1f}" for lab in labels)
                     + f" (optimal {t['optimal']:.1f}, converged within {t['tolerance']:.1f}); first {j} episodes "
                     + ", ".join(f"{lab} {t[lab][f'first_{j}']['mean']:.1f}" for lab in labels)
                     + "; final policy's exact expected return "
                     + ", ".join(f"{lab} {t[lab]['final_policy_return']['mean']:.1f}" for lab in labels
                                 if t[lab]["final_policy_return"])
                     + ". Against model transfer (not in the paper; SEAPoT minus model transfer, average reward "
                     + "per episode, paired by run): " + "; ".join(
                         f"{case} {m['difference']['mean']:+.1f} [{m['difference']['low']:+.1f}, "
                         f"{m['difference']['high']:+.1f}] (SEAPoT {m['seapot']['mean']:.1f}, model transfer "
                         f"{m['model_transfer']['mean']:.1f}, optimal {m['optimal']:.1f})"
                         for case, m in t["against model transfer"].items()))
    table = []
    for env, t in rows.items():
        table += _markdown(f"{env}, target `{TARGETS[env].name}` (optimal {t['optimal']:.1f})", t, labels, data)
        removed = t["against model transfer"]["obstacle taken away"]["table"]
        table += _markdown(f"{env}, target `{REMOVED[env].name}` (optimal {removed['optimal']:.1f})", removed,
                           [SEAPOT.label, MODEL_TRANSFER.label], data)
    return {"per_env": rows, "checks": checks, "verdict": verdict, "summary": "; ".join(parts) + ".",
            "table": table}


def _markdown(caption: str, t: dict[str, Any], labels: list[str], data: ClaimData,
              extra: dict[str, list[str]] | None = None) -> list[str]:
    """A `_final_table` as markdown: one row per method (and `extra` columns: name -> cells)."""
    k = min(FINAL_EPISODES, data.options.episodes)
    j = min(JUMP_EPISODES, data.options.episodes)
    extra = extra or {}
    head = ["method", "average", f"first {j}", f"last {k}", "final policy (exact)", "success", *extra]
    lines = [f"*{caption}*", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, lab in enumerate(labels):
        row = t[lab]
        fin = row["final_policy_return"]
        cells = [lab, _ci(row["average"]), _ci(row[f"first_{j}"]), _ci(row[f"last_{k}"]),
                 "-" if not fin else _ci(fin), f"{row['success_rate']:.2f}", *(v[i] for v in extra.values())]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def _ci(c: dict[str, float]) -> str:
    return f"{c['mean']:.1f} [{c['low']:.1f}, {c['high']:.1f}]"


# ---- claim 5: task difference ----------------------------------------------------------------


def _task_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, t, m) for env in envs for t in TASKS for m in (RMAX, SEAPOT)]


def _analyse_tasks(data: ClaimData) -> dict[str, Any]:
    rows = {}
    for env in data.claim.envs(data.options):
        per = {}
        for t in TASKS:
            no = data.get(env, RMAX.label, t.name).rewards.sum(axis=1)
            se = data.get(env, SEAPOT.label, t.name).rewards.sum(axis=1)
            per[t.name] = {"delta": data.delta[(env, t.name)], "accumulated_seapot": mean_ci(se),
                           "accumulated_no_transfer": mean_ci(no), "transfer_gain": paired_diff_ci(se, no),
                           "optimal_accumulated": data.optimal[(env, t.name)] * data.options.episodes}
        rows[env] = per
    env = data.claim.envs(data.options)[0]
    per = rows[env]
    by_delta = sorted(per, key=lambda n: per[n]["delta"])
    close, far = by_delta[0], by_delta[-1]
    helps_close = per[close]["transfer_gain"]["low"] > 0
    hurts_far = per[far]["transfer_gain"]["high"] < 0
    seapot_degrades = all(per[b]["accumulated_seapot"]["mean"] < per[a]["accumulated_seapot"]["mean"]
                          for a, b in zip(by_delta, by_delta[1:]))
    verdict = "supported" if helps_close and hurts_far else ("partly supported" if helps_close or hurts_far else "not supported")
    text = (f"{env}: " + "; ".join(f"{n} (Delta {per[n]['delta']}): SEAPoT {per[n]['accumulated_seapot']['mean']:.0f}, "
                                   f"no transfer {per[n]['accumulated_no_transfer']['mean']:.0f}, gain "
                                   f"{per[n]['transfer_gain']['mean']:.0f} [{per[n]['transfer_gain']['low']:.0f}, "
                                   f"{per[n]['transfer_gain']['high']:.0f}]" for n in by_delta)
            + f". Transfer {'helps' if helps_close else 'does not clearly help'} the closest target ({close}) and "
            + f"{'hurts' if hurts_far else 'does not hurt'} the farthest ({far}); SEAPoT's own accumulated reward "
            + f"{'falls' if seapot_degrades else 'does not fall monotonically'} as Delta grows.")
    return {"per_env": rows, "verdict": verdict, "summary": text,
            "checks": {"transfer helps the closest target": helps_close,
                       "negative transfer on the farthest target": hurts_far,
                       "SEAPoT degrades as Delta grows": seapot_degrades}}


# ---- not claims of the paper: what this implementation's own choices add, and n -------------

def _params(d: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted((k, list(v) if isinstance(v, tuple) else v) for k, v in d.items()))


# SEAPoT as the paper describes it, then each choice beyond the paper switched on alone (the
# default's value of one field of `seapot.transfer.PAPER`), then the default without each of
# them (that field at the paper's value), then the default (all of them).
_EXTENSIONS = (  # (the paper plus it, the default without it, the default's values[, the paper's values])
    ("+ model change signal", "default, Bayesian signal only", {"signals": ("bocpd", "model")}),
    ("+ target model in the sub-spaces", "default, sub-spaces learned afresh", {"target_model": True},
     {"target_model": False, "composition": "paper", "potential": "source_value"}),
    ("+ planning composition", "default, the paper's composition", {"composition": "planning", "target_model": True},
     {"composition": "paper"}),
    ("+ model optimism", "default, classic R-MAX optimism", {"optimism": "model"}),
    ("+ target-value potential", "default, source-value potential", {"potential": "target_value", "target_model": True},
     {"potential": "source_value"}),
    ("+ no active exploration", "default, active exploration 10% a cycle", {"active_epsilon": 0.0, "active_per": "step"}),
    ("+ no regrowing", "default, sub-spaces regrown", {"regrow": False}),
    ("+ shared task slices", "default, task slices apart", {"share_dynamics": True}),
    ("+ m_new from the source's noise", "default, m_new = 1", {"m_new": 0}),
    ("+ target model, widening", "default, no widening", {"target_model": True, "widen": 0.75, "opened": "explore"},
     {"widen": None}),
    ("+ target model, widening, hopes where the sensor sees farther", "default, sub-spaces where it sees farther",
     {"target_model": True, "widen": 0.75, "opened": "hope"}, {"opened": "explore"}),
)


def _paper_values(ext: tuple) -> dict[str, Any]:
    """The paper's values of an extension's fields (given where the fields hang together)."""
    return ext[3] if len(ext) > 3 else {k: PAPER[k] for k in ext[2]}


SEAPOT_PAPER = MethodSpec("SEAPoT as in the paper", "seapot", _params(PAPER))
ABLATION = (SEAPOT_PAPER, *(MethodSpec(e[0], "seapot", _params({**PAPER, **e[2]})) for e in _EXTENSIONS),
            *(MethodSpec(e[1], "seapot", _params(_paper_values(e))) for e in _EXTENSIONS),
            MethodSpec("SEAPoT (default)", "seapot"))
SIGNAL_NAMES = ("bocpd", "model", "active", "again")  # "short" starts no sub-space


def _ablation_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m, evaluate=True) for env in envs for m in ABLATION]


def _started(a: ArmResult) -> dict[str, float]:
    """Sub-spaces started per run, by the signal that started them (mean over runs)."""
    return {sig: float(np.mean([r.get("started", {}).get(sig, 0) for r in a.records])) for sig in SIGNAL_NAMES}


def _analyse_ablation(data: ClaimData) -> dict[str, Any]:
    labels = [m.label for m in ABLATION]
    rows, table, parts = {}, [], []
    k = min(FINAL_EPISODES, data.options.episodes)
    for env in data.claim.envs(data.options):
        t = _final_table(data, env, labels, TARGETS[env].name)
        started = {lab: _started(data.get(env, lab)) for lab in labels}
        for lab in labels:
            t[lab]["subspaces_started"] = started[lab]
        rows[env] = t
        cells = [" / ".join(f"{started[lab][sig]:.1f}" for sig in SIGNAL_NAMES) for lab in labels]
        table += _markdown(f"{env}, target `{TARGETS[env].name}` (optimal {t['optimal']:.1f}); sub-spaces started "
                           f"per run by the {' / '.join(SIGNAL_NAMES)} signals", t, labels, data,
                           {"sub-spaces started (" + " / ".join(SIGNAL_NAMES) + ")": cells})
        paper, default = t[labels[0]], t[labels[-1]]
        parts.append(f"{env}: SEAPoT as in the paper averages {paper['average']['mean']:.1f} per episode "
                     f"(last {k}: {paper[f'last_{k}']['mean']:.1f}), the default {default['average']['mean']:.1f} "
                     f"(last {k}: {default[f'last_{k}']['mean']:.1f}); optimal {t['optimal']:.1f}")
    return {"per_env": rows, "verdict": "measured", "table": table,
            "summary": "; ".join(parts) + ". The table gives each extension switched on alone, from SEAPoT as "
                       "in the paper (+ ...), then the default with each back at the paper's value (default, ...)."}


CLOSURE_SIZES = (1, 2, 3, 4, 6)
CLOSURE_METHODS = tuple(MethodSpec(f"{base.label}, n = {n}", "seapot", _params({**dict(base.params), "n": n}))
                        for base in (MethodSpec("SEAPoT", "seapot"), SEAPOT_PAPER) for n in CLOSURE_SIZES)


def _closure_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m) for env in envs for m in CLOSURE_METHODS]


def _analyse_closure(data: ClaimData) -> dict[str, Any]:
    """Regret over the run (the optimal expected return times the episodes, minus the rewards
    collected), for each n, SEAPoT and SEAPoT as in the paper."""
    rows, table, varies = {}, [], []
    for env in data.claim.envs(data.options):
        opt = data.optimal[(env, TARGETS[env].name)]
        per = {}
        for m in CLOSURE_METHODS:
            a = data.get(env, m.label)
            per[m.label] = mean_ci(opt * a.rewards.shape[1] - a.rewards.sum(axis=1))
        rows[env] = {"optimal": opt, "regret": per}
        head = ["variant", *(f"n = {n}" for n in CLOSURE_SIZES)]
        table += [f"*{env}, target `{TARGETS[env].name}`: regret over {data.options.episodes} episodes "
                  f"(optimal {opt:.1f} per episode)*", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for base in ("SEAPoT", SEAPOT_PAPER.label):
            cells = [_ci(per[f"{base}, n = {n}"]) for n in CLOSURE_SIZES]
            table.append(f"| {base} | " + " | ".join(cells) + " |")
            vals = [per[f"{base}, n = {n}"] for n in CLOSURE_SIZES]
            lo, hi = min(vals, key=lambda v: v["mean"]), max(vals, key=lambda v: v["mean"])
            varies.append(hi["low"] > lo["high"])
        table.append("")
    verdict = "supported" if all(varies) else ("partly supported" if any(varies) else "not supported")
    summary = ("Regret by n (mean [95% CI]); the paper's Theorem 3.11 says it depends on n through the sub-space's "
               "diameter. " + "; ".join(
                   f"{env}: " + ", ".join(f"{lab} {r['mean']:.0f}" for lab, r in row["regret"].items())
                   for env, row in rows.items())
               + (". The regret changes with n (the best and worst n's intervals are apart) for every variant"
                  if all(varies) else ". For some variant the regret does not change significantly with n"))
    return {"per_env": rows, "verdict": verdict, "table": table, "summary": summary + "."}


CLAIMS: dict[str, Claim] = {c.name: c for c in (
    Claim(1, "learning-improvement", "Learning improvement grows with the state space (Figure 2)",
          "The learning improvement, the accumulated reward without transfer divided by the accumulated "
          "reward with SEAPoT, grows with the state space: taxi-like (2,000) < household (8,000) < "
          "Minecraft-like (about 63,000).",
          ("taxi", "household", "minecraft"), _transfer_arms, _analyse_improvement),
    Claim(2, "jump-start", "Jump start over learning without transfer (Figure 3)",
          "SEAPoT's early-episode rewards are far above those of learning the target without transfer.",
          ("taxi", "household", "minecraft"), _transfer_arms, _analyse_jump),
    Claim(3, "exploration", "SEAPoT against random and epsilon-greedy exploration (Figure 4)",
          "SEAPoT converges to the optimal policy, where random exploration and epsilon-greedy exploration "
          "(10%) after a detected change do not; the explorer is pluggable (R-MAX, Q-learning).",
          ("household",), _exploration_arms, _analyse_exploration),
    Claim(4, "baselines", "SEAPoT against PPR, RS, BPR and Dyna-Q (Figure 5)",
          "SEAPoT's average reward beats probabilistic policy reuse (PPR) and policy transfer with reward "
          "shaping (RS); RS converges to a similar policy but loses the jump start; Bayesian policy reuse "
          "(BPR) does not converge when the target is not in its library; Dyna-Q does not converge within "
          "100 episodes.",
          ("household",), _baseline_arms, _analyse_baselines),
    Claim(5, "task-difference", "Task difference and negative transfer (Figures 6-8)",
          "Targets T2, T3, T4 differ from the source T1 by different Delta; transfer helps the close ones and "
          "hurts (negative transfer) the far one.",
          ("taxi-nav",), _task_arms, _analyse_tasks),
    Claim(6, "ablation", "Ablation: SEAPoT as in the paper, each extension on its own, and the default",
          "Not a claim of the paper. The evaluated SEAPoT differs from the paper's in several choices (see "
          "SeapotConfig.paper()); each is switched on alone, from SEAPoT as the paper describes it.",
          ("household",), _ablation_arms, _analyse_ablation, in_all=False),
    Claim(7, "closure-size", "Regret as a function of n (section 3, Theorem 3.11)",
          "The regret SEAPoT accumulates depends on the step size n of the n-step closure.",
          ("household", "minecraft"), _closure_arms, _analyse_closure, in_all=False),
)}


def get_claim(name: str) -> Claim:
    try:
        return CLAIMS[name]
    except KeyError:
        raise ConfigError(f"unknown experiment {name!r}; experiments: {', '.join(CLAIMS)}, all, studies") from None
