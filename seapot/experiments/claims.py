"""The paper's section 7 as seven experiments: what each runs, and how each is measured.

Claims 1-5 are the paper's; 6 (the ablation) and 7 (regret by n) are studies of this
project's choices and of Theorem 3.11. Every experiment is a set of arms (environment x target
x method), each run `runs` times for `episodes` episodes with the paper's rewards (-1 a step,
+20 on completion, -10 for an invalid pick up or put down) and 80/20 slip dynamics, and an
analysis that turns the per-episode rewards into the claim's numbers and a verdict.

The arms: "SEAPoT" is the paper's algorithm (`seapot-paper`, docs/paper.md), and the verdicts
are about it. Beside it in every claim run this project's default (`seapot`) and the same agent
without sub-spaces (`no_subspace`: the target model and planning alone), so that each claim says
what selective exploration added; model transfer joins claims 1, 4 and 5. Verdicts come from
paired comparisons over runs (the runs share seeds): a sign test and a bootstrap interval of the
mean difference (`seapot.experiments.stats.paired`).

Source knowledge is exact by default (the source world solved: the paper counts source learning
as sunk cost); `Options.source = "learned"` learns every source task with R-MAX instead
(`SOURCE_EPISODES` episodes, once per source world), the paper's premise of incomplete prior
knowledge, and the ablation always has both SEAPoTs with a learned source. Learned sources
are not the default because they leave states no source episode met, where every transfer
method wanders to the step limit, and cost each run 4-300 times more (docs/experiments.md).
The task difference Delta is computed from exact tables and estimated from a few target
episodes against the learned source, as the paper's section 5 does.

Targets are furniture moved onto the source policy's walkways, chosen so that the source
policy, followed blindly, really fails there (its exact expected return drops to a small
fraction of the optimum) while the target's own optimum is only a few steps worse than the
source's: the paper's setting of a small local change. The paper does not give a step limit
per episode. Here it is the env's own, 10 x the house's cells (250 taxi, 1,000 household,
7,920 Minecraft-like steps), as in the paper's Malmo setting; `max_steps` sets one limit for
every environment instead.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from seapot.exceptions import ConfigError
from seapot.experiments.stats import ahead, behind, mean_ci, paired, ratio_ci, spread, verdict_text
from seapot.registry import get_method
from seapot.run.jobs import Job, canonical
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


def scenario(env: str, target: Variant, opt: Options, source: Variant | None = None,
             source_kind: str | None = None) -> dict[str, Any]:
    """The scenario of one environment and target: its house and task, the target's edits, and
    the source world's, solved exactly or learned by R-MAX for `SOURCE_EPISODES[env]` episodes
    (`source_kind`, default the options')."""
    base = ENVS[env]
    limit = opt.max_steps if opt.max_steps is not None else dict(opt.env_max_steps).get(
        env, EPISODE_LIMITS.get(env))
    task = {**base["task"], **({"max_steps": int(limit)} if limit is not None else {})}
    out = {"name": f"{env}-{target.name}", "world": dict(base["world"]), "task": task,
           "agent": {"seed": int(opt.seed)}, "target": target.edits()}
    src = source.edits() if source is not None else {}
    if (source_kind or opt.source) == "learned":
        src["learn_episodes"] = int(opt.source_episodes or SOURCE_EPISODES[env])
    if src:
        out["source"] = src
    return out


def make_env(env: str, world: Variant, opt: Options):
    """A fresh env of `env` whose world is `world` (the scenario's target)."""
    from seapot.run.jobs import scenario_from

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
# R-MAX episodes that learn each source task (random starts). Learning runs until few new pairs
# are met: the learned taxi policy then scores -8.9 in the source against the optimal -4.7, the
# household's -44.4 against -29.5 (states never met keep no policy), the paper's premise of
# incomplete prior knowledge.
SOURCE_EPISODES = {"taxi": 200, "household": 200, "minecraft": 100, "taxi-nav": 200}
SOURCE_KINDS = ("exact", "learned")
ESTIMATE_EPISODES = 5  # target episodes that estimate Delta (section 5's "a few")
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
    env_max_steps: tuple[tuple[str, int], ...] = ()  # per env, where max_steps is None (--quick)
    source: str = "exact"  # "exact": the source world solved; "learned": by R-MAX (SOURCE_EPISODES)
    source_episodes: int | None = None  # None: SOURCE_EPISODES (R-MAX episodes learning each source)

    def __post_init__(self) -> None:
        if self.source not in SOURCE_KINDS:
            raise ConfigError(f"unknown source {self.source!r}; sources: {', '.join(SOURCE_KINDS)}")


@dataclass(frozen=True)
class Arm:
    """One curve of a claim: a method in a target of an environment."""

    env: str
    target: Variant
    method: MethodSpec
    evaluate: bool = False
    library: tuple[Variant, ...] = ()
    source: Variant | None = None  # None: the house as built (SOURCE)
    source_kind: str | None = None  # "exact" or "learned" for this arm; None: the options'

    def jobs(self, opt: Options) -> list[Job]:
        text = canonical(scenario(self.env, self.target, opt, self.source, self.source_kind))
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
    study: bool = False  # not a claim of the paper: a study of this project's choices
    runs: int | None = None  # at most this many runs (a study's budget); None: the options'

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

    def options(self, opt: Options) -> Options:
        """The options this claim runs with (a study caps the runs)."""
        if self.runs is None or opt.runs <= self.runs:
            return opt
        return dataclasses.replace(opt, runs=self.runs)

    def jobs(self, opt: Options) -> list[Job]:
        opt = self.options(opt)
        return [job for arm in self.all_arms(opt) for job in arm.jobs(opt)]


@dataclass
class ClaimData:
    """A claim's results, ready for analysis and plotting."""

    claim: Claim
    options: Options
    arms: list[ArmResult]
    optimal: dict[tuple[str, str], float]  # (env, target) -> optimal expected return
    delta: dict[tuple[str, str], int]  # (env, target) -> task difference from the source (exact tables)
    delta_estimated: dict[tuple[str, str], int] = field(default_factory=dict)  # from a few target episodes

    def get(self, env: str, method_label: str, target: str | None = None) -> ArmResult:
        for a in self.arms:
            if a.arm.env == env and a.arm.method.label == method_label and (target is None or a.arm.target.name == target):
                return a
        raise KeyError((env, method_label, target))


def collect(claim: Claim, opt: Options, results: dict[str, dict[str, Any]],
            cache_dir: str | None = None) -> ClaimData:
    """Gather a claim's stored results into arrays, plus optimal returns and task differences."""
    arms, optimal, delta, estimated = [], {}, {}, {}
    opt = claim.options(opt)
    for arm in claim.all_arms(opt):
        jobs = arm.jobs(opt)
        recs = [results[j.key] for j in jobs]
        fin = np.array([np.nan if r.get("final_policy_return") is None else r["final_policy_return"] for r in recs])
        arms.append(ArmResult(arm, np.array([r["rewards"] for r in recs]), np.array([r["steps"] for r in recs]),
                              np.array([r["successes"] for r in recs]), fin, recs))
        key = (arm.env, arm.target.name)
        if key not in optimal:
            job = jobs[0]
            optimal[key] = _optimal_return(job, cache_dir)
            delta[key] = _delta(job)
            if claim.name == "task-difference":
                estimated[key] = _estimated_delta(job, arm.env, opt, cache_dir)
    return ClaimData(claim, opt, arms, optimal, delta, estimated)


_OPTIMA: dict[str, float] = {}  # the target's optimal return, per target world and task


def _optimal_return(job: Job, cache_dir: str | None) -> float:
    """The optimal policy's exact expected return in the job's target; every claim of one
    `experiment all` shares it (on the Minecraft-like house it costs seconds per claim)."""
    from seapot.run.cache import score_policy, target_reference

    data = json.loads(job.scenario)
    key = canonical({k: v for k, v in data.items() if k not in ("source", "agent", "name")})
    if key not in _OPTIMA:
        ref = target_reference(job, cache_dir)
        _OPTIMA[key] = score_policy(job, ref["optimal_policy"], cache_dir)
    return _OPTIMA[key]


def _delta(job: Job) -> int:
    from seapot.envs.contract import contract
    from seapot.task_difference import task_difference

    scenario = job.load()
    src = contract(scenario.make_source_env()).model()
    tgt = contract(scenario.make_env()).model()
    return task_difference(src, tgt).delta


def _estimated_delta(job: Job, env: str, opt: Options, cache_dir: str | None) -> int:
    """Delta between a source learned by R-MAX (whatever source the claim runs with: the paper's
    agent only has its learned model) and `ESTIMATE_EPISODES` R-MAX episodes in the target."""
    from seapot.run.cache import source_knowledge
    from seapot.task_difference import estimate_task_difference

    data = json.loads(job.scenario)
    data.setdefault("source", {})["learn_episodes"] = int(opt.source_episodes or SOURCE_EPISODES[env])
    learned = dataclasses.replace(job, scenario=canonical(data))
    scenario = learned.load()
    rng = np.random.default_rng([scenario.seed, 5])
    return estimate_task_difference(source_knowledge(scenario, cache_dir), scenario.make_env(), ESTIMATE_EPISODES,
                                    rng).delta


def converged(final: dict[str, float], optimal: float) -> bool:
    """The last episodes' mean reward is within the tolerance of the optimal expected return."""
    tol = max(5.0, CONVERGENCE_TOLERANCE * abs(optimal))
    return final["mean"] >= optimal - tol


def _tolerance(optimal: float) -> float:
    return max(5.0, CONVERGENCE_TOLERANCE * abs(optimal))


# ---- the arms every claim shares, and how a claim's table is made -----------------------------

RMAX = MethodSpec("R-MAX (no transfer)", "rmax")
SEAPOT = MethodSpec("SEAPoT", "seapot-paper")  # the paper's algorithm: the claims are about it
DEFAULT = MethodSpec("SEAPoT, this project's extensions", "seapot")
NO_SUBSPACE = MethodSpec("no sub-spaces (target model, planning)", "no_subspace")
MODEL_TRANSFER = MethodSpec("model transfer", "model_transfer")
TRANSFER = (SEAPOT, DEFAULT, NO_SUBSPACE)  # in every claim


def _per_run(a: ArmResult, measure: str, k: int) -> np.ndarray:
    """One number per run: the "average" reward per episode, "accumulated", "first" k or "last" k."""
    r = a.rewards
    return {"average": lambda: r.mean(axis=1), "accumulated": lambda: r.sum(axis=1),
            "first": lambda: r[:, :k].mean(axis=1), "last": lambda: r[:, -k:].mean(axis=1)}[measure]()


def _row(data: ClaimData, a: ArmResult) -> dict[str, Any]:
    """What every table says of one arm: mean [CI], median and worst run of each measure."""
    k, j = min(FINAL_EPISODES, data.options.episodes), min(JUMP_EPISODES, data.options.episodes)
    final = a.final_return
    return {"average": spread(_per_run(a, "average", 0)), "accumulated": spread(_per_run(a, "accumulated", 0)),
            f"first_{j}": spread(_per_run(a, "first", j)), f"last_{k}": spread(_per_run(a, "last", k)),
            "final_policy_return": mean_ci(final) if np.isfinite(final).all() and final.size else None,
            "success_rate": float(a.success.mean())}


def _compare(data: ClaimData, env: str, target: str, a: str, b: str, measure: str = "average") -> dict[str, Any]:
    """Arm `a` minus arm `b`, run by run, by `measure` (see `_per_run`)."""
    k = min(JUMP_EPISODES if measure == "first" else FINAL_EPISODES, data.options.episodes)
    return paired(_per_run(data.get(env, a, target), measure, k), _per_run(data.get(env, b, target), measure, k))


def _added(data: ClaimData, env: str, target: str, measure: str = "average",
           paper: str = SEAPOT.label) -> dict[str, Any]:
    """What selective exploration added: each SEAPoT (the paper's is the arm labelled `paper`)
    minus `no_subspace`, paired by run."""
    return {lab: _compare(data, env, target, lab, NO_SUBSPACE.label, measure) for lab in (paper, DEFAULT.label)}


def _added_text(added: dict[str, Any], measure: str = "average reward per episode") -> str:
    return (f"Selective exploration added over `no_subspace` ({measure}, paired by run): "
            + "; ".join(f"{lab} {verdict_text(c)}" for lab, c in added.items()))


def _table(data: ClaimData, env: str, target: str, labels: list[str], ref: str | None,
           caption: str, measure: str = "average") -> list[str]:
    """Markdown: one row per method; the last column pairs it with `ref` by `measure`."""
    k, j = min(FINAL_EPISODES, data.options.episodes), min(JUMP_EPISODES, data.options.episodes)
    head = ["method", "average [95% CI]", "median run", "worst run", f"first {j}", f"last {k}",
            "final policy (exact)", "success"]
    if ref is not None:
        head.append(f"minus {ref} ({measure}, paired)")
    lines = [f"*{caption}*", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for lab in labels:
        row = _row(data, data.get(env, lab, target))
        fin = row["final_policy_return"]
        cells = [lab, _ci(row["average"]), f"{row['average']['median']:.1f}", f"{row['average']['worst']:.1f}",
                 f"{row[f'first_{j}']['mean']:.1f}", f"{row[f'last_{k}']['mean']:.1f}", "-" if not fin else _ci(fin),
                 f"{row['success_rate']:.2f}"]
        if ref is not None:
            cells.append("-" if lab == ref else _paired_cell(_compare(data, env, target, lab, ref, measure)))
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def _paired_cell(c: dict[str, Any]) -> str:
    return f"{c['mean']:+.1f} [{c['low']:+.1f}, {c['high']:+.1f}], {c['wins']}/{c['n']} ahead, p {c['p']:.2g}"


def _ci(c: dict[str, float]) -> str:
    return f"{c['mean']:.1f} [{c['low']:.1f}, {c['high']:.1f}]"


def _rows(data: ClaimData, env: str, target: str, labels: list[str]) -> dict[str, Any]:
    return {lab: _row(data, data.get(env, lab, target)) for lab in labels}


def converged_row(row: dict[str, Any], optimal: float, k: int) -> bool:
    return converged(row[f"last_{k}"], optimal)


# ---- claims 1 and 2: SEAPoT against learning without transfer -------------------------------

CLAIM1_METHODS = (RMAX, *TRANSFER, MODEL_TRANSFER)


def _transfer_arms(envs: tuple[str, ...]) -> list[Arm]:
    # Scored exactly where it is cheap, so that claim 4 and the studies share these runs.
    return [Arm(env, TARGETS[env], m, evaluate=env != "minecraft") for env in envs for m in CLAIM1_METHODS]


def _analyse_improvement(data: ClaimData) -> dict[str, Any]:
    rows, table, labels = {}, [], [m.label for m in CLAIM1_METHODS]
    for env in data.claim.envs(data.options):
        target = TARGETS[env].name
        no = data.get(env, RMAX.label).rewards.sum(axis=1)
        ratios = {}
        for m in CLAIM1_METHODS[1:]:
            acc = data.get(env, m.label).rewards.sum(axis=1)
            ratios[m.label] = ratio_ci(no, acc)
        rows[env] = {"states": STATES[env], "improvement": ratios, "methods": _rows(data, env, target, labels),
                     "seapot_minus_no_transfer": _compare(data, env, target, SEAPOT.label, RMAX.label, "accumulated"),
                     "added": _added(data, env, target, "accumulated")}
        cells = [f"{ratios[m.label]['mean']:.2f} [{ratios[m.label]['low']:.2f}, {ratios[m.label]['high']:.2f}]"
                 for m in CLAIM1_METHODS[1:]]
        table += [f"*{env} ({STATES[env]:,} states): learning improvement, no-transfer accumulated reward / the "
                  "method's (95% bootstrap interval)*", "", "| " + " | ".join(m.label for m in CLAIM1_METHODS[1:]) + " |",
                  "|" + "---|" * len(cells), "| " + " | ".join(cells) + " |", ""]
        table += _table(data, env, target, labels, RMAX.label,
                        f"{env}, target `{target}` (optimal {data.optimal[(env, target)]:.1f} per episode)", "accumulated")
    order = sorted(rows, key=lambda e: STATES[e])
    imp = [rows[e]["improvement"][SEAPOT.label] for e in order]
    signs_ok = all(rows[e]["methods"][SEAPOT.label]["accumulated"]["mean"] < 0 for e in order)
    grows = len(imp) > 1 and all(b["mean"] > a["mean"] for a, b in zip(imp, imp[1:]))
    separated = len(imp) > 1 and all(b["low"] > a["high"] for a, b in zip(imp, imp[1:]))
    helps = all(ahead(rows[e]["seapot_minus_no_transfer"]) for e in order)
    checks = {"SEAPoT's improvement grows with the state space": grows,
              "neighbouring improvements' intervals are apart": separated,
              "SEAPoT is ahead of learning without transfer in every environment (paired)": helps}
    verdict = "supported" if grows and signs_ok and separated and helps else (
        "partly supported" if grows and signs_ok else "not supported")
    text = ("Learning improvement of SEAPoT (the paper's algorithm) by state count: "
            + ", ".join(f"{e} ({STATES[e]:,} states) {i['mean']:.2f} [{i['low']:.2f}, {i['high']:.2f}]"
                        for e, i in zip(order, imp))
            + (". It grows with the state space" if grows else ". It does not grow monotonically with the state space")
            + ("" if separated or not grows else " (but neighbouring 95% intervals overlap)")
            + ("" if signs_ok else "; SEAPoT's accumulated reward is positive somewhere, so the ratio's sign is not "
               "meaningful there") + ". SEAPoT minus no transfer, accumulated reward: "
            + "; ".join(f"{e} {verdict_text(rows[e]['seapot_minus_no_transfer'])}" for e in order) + ". "
            + " ".join(f"{e}: " + _added_text(rows[e]["added"], "accumulated reward") + "." for e in order)
            + " The ratio depends on the step limit: an episode that fails costs up to the limit, for either method.")
    return {"per_env": rows, "verdict": verdict, "summary": text, "checks": checks, "table": table}


def _analyse_jump(data: ClaimData) -> dict[str, Any]:
    rows, ok, table, parts = {}, [], [], []
    j = min(JUMP_EPISODES, data.options.episodes)
    labels = [m.label for m in CLAIM1_METHODS]
    for env in data.claim.envs(data.options):
        target = TARGETS[env].name
        diff = _compare(data, env, target, SEAPOT.label, RMAX.label, "first")
        first = {lab: spread(data.get(env, lab).rewards[:, 0]) for lab in labels}
        rows[env] = {"first_episode": first, "methods": _rows(data, env, target, labels), "difference": diff,
                     "optimal": data.optimal[(env, target)], "added": _added(data, env, target, "first")}
        # "far above": ahead run by run, and at least half-way from no transfer to the optimum
        no = rows[env]["methods"][RMAX.label][f"first_{j}"]["mean"]
        ok.append(ahead(diff) and diff["mean"] >= 0.5 * (rows[env]["optimal"] - no))
        table += _table(data, env, target, labels, RMAX.label,
                        f"{env}, target `{target}` (optimal {rows[env]['optimal']:.1f}); the pairing is over the "
                        f"first {j} episodes' mean", "first")
        parts.append(f"{env}: SEAPoT minus no transfer over the first {j} episodes {verdict_text(diff)} "
                     f"(SEAPoT {rows[env]['methods'][SEAPOT.label][f'first_{j}']['mean']:.0f}, no transfer {no:.0f}, "
                     f"optimal {rows[env]['optimal']:.1f}). " + _added_text(rows[env]["added"], f"first {j} episodes"))
    verdict = "supported" if all(ok) else ("partly supported" if any(ok) else "not supported")
    return {"per_env": rows, "verdict": verdict, "summary": "; ".join(parts) + ".", "table": table,
            "checks": {"SEAPoT far above no transfer early (ahead, paired, and half-way to the optimum)": all(ok)}}


# ---- claim 3: exploration strategies, under the paper's composition --------------------------

EXPLORER_N = (3, 6)
EXPLORER_KINDS = (("R-MAX explorer", "rmax"), ("Q-learning explorer", "qlearning"),
                  ("random exploration", "random"), ("epsilon-greedy exploration (10%)", "epsilon_greedy"))


def _explorer(label: str, kind: str, n: int) -> MethodSpec:
    # The paper's own settings (R-MAX, n = 3) carry no parameters, so these runs are claim 1's.
    params = ((("explorer", kind),) if kind != "rmax" else ()) + ((("n", n),) if n != 3 else ())
    return MethodSpec(f"SEAPoT, {label}, n = {n}", "seapot-paper", params)


EXPLORERS = tuple(_explorer(label, kind, n) for n in EXPLORER_N for label, kind in EXPLORER_KINDS)


def _exploration_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m, evaluate=True) for env in envs for m in (*EXPLORERS, DEFAULT, NO_SUBSPACE)]


def _analyse_exploration(data: ClaimData) -> dict[str, Any]:
    rows, checks, table, parts = {}, {}, [], []
    k = min(FINAL_EPISODES, data.options.episodes)
    for env in data.claim.envs(data.options):
        target = TARGETS[env].name
        opt = data.optimal[(env, target)]
        labels = [m.label for m in (*EXPLORERS, DEFAULT, NO_SUBSPACE)]
        methods = _rows(data, env, target, labels)
        rows[env] = {"optimal": opt, "tolerance": _tolerance(opt), "methods": methods,
                     "added": _added(data, env, target, paper=EXPLORERS[0].label)}
        for n in EXPLORER_N:
            rmax, rand, eps = (_explorer(lab, kind, n).label for lab, kind in EXPLORER_KINDS[:1] + EXPLORER_KINDS[2:])
            vs = {o: _compare(data, env, target, rmax, o) for o in (rand, eps)}
            rows[env][f"n = {n}"] = vs
            checks[f"{env}, n = {n}"] = {
                "R-MAX explorer's average reward beats random exploration's (paired)": ahead(vs[rand]),
                "R-MAX explorer's average reward beats epsilon-greedy's (paired)": ahead(vs[eps]),
                "R-MAX explorer converges": converged_row(methods[rmax], opt, k),
                "random exploration does not converge": not converged_row(methods[rand], opt, k),
                "epsilon-greedy exploration does not converge": not converged_row(methods[eps], opt, k)}
            parts.append(f"{env}, n = {n}: R-MAX explorer minus random {verdict_text(vs[rand])}; minus "
                         f"epsilon-greedy {verdict_text(vs[eps])}")
            table += _table(data, env, target, [m.label for m in EXPLORERS if m.label.endswith(f"n = {n}")], rmax,
                            f"{env}, target `{target}`, n = {n}, the paper's composition (optimal {opt:.1f}, "
                            f"converged within {_tolerance(opt):.1f} over the last {k})")
        table += _table(data, env, target, [EXPLORERS[0].label, DEFAULT.label, NO_SUBSPACE.label], NO_SUBSPACE.label,
                        f"{env}: the paper's SEAPoT (R-MAX explorer, n = 3), the default and `no_subspace`")
        parts.append(_added_text(rows[env]["added"]))
    by_reward = all(v for c in checks.values() for q, v in c.items() if "beats" in q)
    by_convergence = all(v for c in checks.values() for q, v in c.items() if "converge" in q)
    verdict = "supported" if by_reward and by_convergence else (
        "partly supported" if by_reward or by_convergence else "not supported")
    return {"per_env": rows, "verdict": verdict, "checks": checks, "table": table,
            "summary": "Average reward per episode, paired by run (the paper's Figure 4 measure), and convergence "
                       f"(the last {k} episodes' mean within the tolerance of the optimum): " + "; ".join(parts)
                       + f". By average reward the paper's order {'holds' if by_reward else 'does not hold'} at every "
                       f"n; by convergence it {'holds' if by_convergence else 'does not hold'}."}


# ---- claim 4: the policy reuse baselines -----------------------------------------------------

BASELINES = (
    *TRANSFER,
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
REMOVED_METHODS = (*TRANSFER, MODEL_TRANSFER)


def _baseline_arms(envs: tuple[str, ...]) -> list[Arm]:
    return ([Arm(env, TARGETS[env], m, evaluate=True, library=LIBRARY[env] if get_method(m.method).uses_library else ())
             for env in envs for m in BASELINES]
            + [Arm(env, REMOVED[env], m, evaluate=True, source=TARGETS[env])
               for env in envs for m in REMOVED_METHODS])


def _analyse_baselines(data: ClaimData) -> dict[str, Any]:
    labels = [m.label for m in BASELINES]
    k = min(FINAL_EPISODES, data.options.episodes)
    rows, checks, table, parts = {}, {}, [], []
    for env in data.claim.envs(data.options):
        target, removed = TARGETS[env].name, REMOVED[env].name
        opt = data.optimal[(env, target)]
        methods = _rows(data, env, target, labels)
        vs = {o: _compare(data, env, target, SEAPOT.label, o) for o in ("PPR", "RS", MODEL_TRANSFER.label)}
        vs["RS (first episodes)"] = _compare(data, env, target, SEAPOT.label, "RS", "first")
        taken = {lab: _compare(data, env, removed, lab, MODEL_TRANSFER.label) for lab in (SEAPOT.label, DEFAULT.label)}
        rows[env] = {"optimal": opt, "methods": methods, "seapot_minus": vs,
                     "removed": {"optimal": data.optimal[(env, removed)],
                                 "methods": _rows(data, env, removed, [m.label for m in REMOVED_METHODS]),
                                 "minus_model_transfer": taken, "added": _added(data, env, removed)},
                     "added": _added(data, env, target)}
        checks[env] = {
            "SEAPoT's average reward beats PPR's (paired)": ahead(vs["PPR"]),
            "SEAPoT's average reward beats RS's (paired)": ahead(vs["RS"]),
            "RS converges to a similar policy": converged_row(methods["RS"], opt, k),
            "RS loses the jump start (SEAPoT ahead over the first episodes, paired)": ahead(vs["RS (first episodes)"]),
            "BPR does not converge (target not in its library)": not converged_row(methods["BPR"], opt, k),
            "Dyna-Q does not converge within the episodes": not converged_row(methods["Dyna-Q"], opt, k)}
        table += _table(data, env, target, labels, SEAPOT.label,
                        f"{env}, target `{target}` (optimal {opt:.1f}); converged: the last {k} within "
                        f"{_tolerance(opt):.1f} of it")
        table += _table(data, env, removed, [m.label for m in REMOVED_METHODS], MODEL_TRANSFER.label,
                        f"{env}, target `{removed}` (optimal {data.optimal[(env, removed)]:.1f}), not in the paper")
        parts.append(f"{env}: SEAPoT minus PPR {verdict_text(vs['PPR'])}; minus RS {verdict_text(vs['RS'])}; minus "
                     f"model transfer {verdict_text(vs[MODEL_TRANSFER.label])}. " + _added_text(rows[env]["added"])
                     + ". Where the obstacle is taken away (not in the paper), minus model transfer: "
                     + "; ".join(f"{lab} {verdict_text(c)}" for lab, c in taken.items()) + ". "
                     + _added_text(rows[env]["removed"]["added"]))
    flat = [v for c in checks.values() for v in c.values()]
    verdict = "supported" if all(flat) else ("partly supported" if any(flat) else "not supported")
    return {"per_env": rows, "checks": checks, "verdict": verdict, "summary": " ".join(parts) + ".", "table": table}


# ---- claim 5: task difference ----------------------------------------------------------------

TASK_METHODS = (RMAX, *TRANSFER, MODEL_TRANSFER)


def _task_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, t, m) for env in envs for t in TASKS for m in TASK_METHODS]


def _analyse_tasks(data: ClaimData) -> dict[str, Any]:
    rows, table = {}, []
    labels = [m.label for m in TASK_METHODS]
    for env in data.claim.envs(data.options):
        per = {}
        for t in TASKS:
            per[t.name] = {"delta": data.delta[(env, t.name)], "delta_estimated": data.delta_estimated.get((env, t.name)),
                           "methods": _rows(data, env, t.name, labels),
                           "gain": {lab: _compare(data, env, t.name, lab, RMAX.label, "accumulated") for lab in labels[1:]},
                           "added": _added(data, env, t.name, "accumulated"),
                           "optimal_accumulated": data.optimal[(env, t.name)] * data.options.episodes}
            table += _table(data, env, t.name, labels, RMAX.label,
                            f"{env}, target {t.name}: {t.description} (Delta {per[t.name]['delta']} from exact tables, "
                            f"{per[t.name]['delta_estimated']} estimated from {ESTIMATE_EPISODES} target episodes; "
                            f"optimal {data.optimal[(env, t.name)]:.1f} per episode)", "accumulated")
        rows[env] = per
    env = data.claim.envs(data.options)[0]
    per = rows[env]
    by_delta = sorted(per, key=lambda n: per[n]["delta"])
    close, far = by_delta[0], by_delta[-1]
    gain = {n: per[n]["gain"][SEAPOT.label] for n in by_delta}
    helps_close, hurts_far = ahead(gain[close]), behind(gain[far])
    acc = {n: per[n]["methods"][SEAPOT.label]["accumulated"]["mean"] for n in by_delta}
    degrades = all(acc[b] < acc[a] for a, b in zip(by_delta, by_delta[1:]))
    est = [per[n]["delta_estimated"] for n in by_delta]
    same_order = all(a is not None and b is not None and a <= b for a, b in zip(est, est[1:]))
    verdict = "supported" if helps_close and hurts_far else ("partly supported" if helps_close or hurts_far else "not supported")
    text = (f"{env}: SEAPoT (the paper's) minus no transfer, accumulated reward, paired by run: "
            + "; ".join(f"{n} (Delta {per[n]['delta']}, estimated {per[n]['delta_estimated']}) {verdict_text(gain[n])}"
                        for n in by_delta)
            + f". Transfer {'helps' if helps_close else 'does not clearly help'} the closest target ({close}) and "
            + f"{'hurts' if hurts_far else 'does not clearly hurt'} the farthest ({far}); SEAPoT's accumulated reward "
            + f"{'falls' if degrades else 'does not fall monotonically'} as Delta grows. Estimated from "
            + f"{ESTIMATE_EPISODES} target episodes, Delta {'keeps' if same_order else 'does not keep'} the exact order. "
            + "The default minus no transfer: " + "; ".join(f"{n} {verdict_text(per[n]['gain'][DEFAULT.label])}"
                                                            for n in by_delta)
            + ". " + " ".join(f"{n}: " + _added_text(per[n]["added"], "accumulated reward") + "." for n in by_delta))
    return {"per_env": rows, "verdict": verdict, "summary": text, "table": table,
            "checks": {"transfer helps the closest target (paired)": helps_close,
                       "negative transfer on the farthest target (paired)": hurts_far,
                       "SEAPoT degrades as Delta grows": degrades,
                       "the estimated Delta keeps the exact order": same_order}}


# ---- not claims of the paper: what this implementation's own choices add, and n -------------

def _params(d: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted((k, list(v) if isinstance(v, tuple) else v) for k, v in d.items()))


# The paper's SEAPoT, then each choice beyond the paper switched on alone (the default's value of
# one field of `seapot.transfer.PAPER`), then the default without each of them (that field at the
# paper's value), then the default (all of them); then both with the exact source.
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


LEARNED = " (source learned by R-MAX)"
ABLATION = (SEAPOT, *(MethodSpec(e[0], "seapot-paper", _params(e[2])) for e in _EXTENSIONS),
            *(MethodSpec(e[1], "seapot", _params(_paper_values(e))) for e in _EXTENSIONS), DEFAULT, NO_SUBSPACE,
            MethodSpec(SEAPOT.label + LEARNED, SEAPOT.method), MethodSpec(DEFAULT.label + LEARNED, DEFAULT.method))
SIGNAL_NAMES = ("bocpd", "model", "active", "again")  # "short" starts no sub-space


def _ablation_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m, evaluate=True, source_kind="learned" if m.label.endswith(LEARNED) else None)
            for env in envs for m in ABLATION]


def _ablation_ref(label: str) -> str:
    """The arm an ablation row is paired with: the paper's for "+ ...", the default's for the rest."""
    if label.startswith("+ ") or label == SEAPOT.label + LEARNED:
        return SEAPOT.label
    return DEFAULT.label


def _started(a: ArmResult) -> dict[str, float]:
    """Sub-spaces started per run, by the signal that started them (mean over runs)."""
    return {sig: float(np.mean([r.get("started", {}).get(sig, 0) for r in a.records])) for sig in SIGNAL_NAMES}


def _analyse_ablation(data: ClaimData) -> dict[str, Any]:
    labels = [m.label for m in ABLATION]
    rows, table, parts = {}, [], []
    k = min(FINAL_EPISODES, data.options.episodes)
    for env in data.claim.envs(data.options):
        target = TARGETS[env].name
        opt = data.optimal[(env, target)]
        methods = _rows(data, env, target, labels)
        pairs = {lab: _compare(data, env, target, lab, _ablation_ref(lab)) for lab in labels
                 if lab not in (SEAPOT.label, DEFAULT.label)}
        started = {lab: _started(data.get(env, lab)) for lab in labels}
        for lab in labels:
            methods[lab]["subspaces_started"] = started[lab]
        rows[env] = {"optimal": opt, "methods": methods, "paired": pairs}
        head = ["variant", "average [95% CI]", f"last {k}", "final policy (exact)",
                "minus its reference (average, paired)", "sub-spaces started (" + " / ".join(SIGNAL_NAMES) + ")"]
        table += [f"*{env}, target `{target}` (optimal {opt:.1f}): each `+ ...` row is paired with the paper's "
                  "SEAPoT, each `default, ...` row (and `no_subspace`) with the default*", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for lab in labels:
            row, fin = methods[lab], methods[lab]["final_policy_return"]
            table.append("| " + " | ".join([
                lab, _ci(row["average"]), f"{row[f'last_{k}']['mean']:.1f}", "-" if not fin else _ci(fin),
                "-" if lab not in pairs else _paired_cell(pairs[lab]),
                " / ".join(f"{started[lab][sig]:.1f}" for sig in SIGNAL_NAMES)]) + " |")
        table.append("")
        moved = [lab for lab, c in pairs.items() if ahead(c) or behind(c)]
        parts.append(f"{env}: the paper's SEAPoT averages {methods[SEAPOT.label]['average']['mean']:.1f} per episode, "
                     f"the default {methods[DEFAULT.label]['average']['mean']:.1f} (optimal {opt:.1f}); rows that "
                     f"differ from their reference (sign test p < 0.05 and the interval apart from 0): "
                     + (", ".join(f"{lab} ({pairs[lab]['mean']:+.1f})" for lab in moved) or "none"))
    return {"per_env": rows, "verdict": "measured", "table": table,
            "summary": "; ".join(parts) + ". A row that measures the same as its reference is a choice without a "
                       "measured effect on this target."}


CLOSURE_SIZES = (1, 2, 3, 4, 6)
CLOSURE_METHODS = tuple(MethodSpec(f"{base.label}, n = {n}", base.method, () if n == 3 else (("n", n),))
                        for base in (SEAPOT, DEFAULT) for n in CLOSURE_SIZES)


def _closure_arms(envs: tuple[str, ...]) -> list[Arm]:
    return [Arm(env, TARGETS[env], m, evaluate=env != "minecraft") for env in envs
            for m in (*CLOSURE_METHODS, NO_SUBSPACE)]


def _analyse_closure(data: ClaimData) -> dict[str, Any]:
    """Regret over the run (the optimal expected return times the episodes, minus the rewards
    collected), for each n, of the paper's SEAPoT and the default."""
    rows, table, varies = {}, [], []
    for env in data.claim.envs(data.options):
        opt = data.optimal[(env, TARGETS[env].name)]
        per = {}
        for m in CLOSURE_METHODS:
            a = data.get(env, m.label)
            per[m.label] = spread(opt * a.rewards.shape[1] - a.rewards.sum(axis=1))
        a = data.get(env, NO_SUBSPACE.label)
        rows[env] = {"optimal": opt, "regret": per,
                     "no_subspace": spread(opt * a.rewards.shape[1] - a.rewards.sum(axis=1))}
        head = ["variant", *(f"n = {n}" for n in CLOSURE_SIZES)]
        table += [f"*{env}, target `{TARGETS[env].name}`: regret over {data.options.episodes} episodes "
                  f"(optimal {opt:.1f} per episode)*", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for base in (SEAPOT.label, DEFAULT.label):
            cells = [_ci(per[f"{base}, n = {n}"]) for n in CLOSURE_SIZES]
            table.append(f"| {base} | " + " | ".join(cells) + " |")
            vals = [per[f"{base}, n = {n}"] for n in CLOSURE_SIZES]
            lo, hi = min(vals, key=lambda v: v["mean"]), max(vals, key=lambda v: v["mean"])
            varies.append(hi["low"] > lo["high"])
        table += [f"| {NO_SUBSPACE.label} (no n) | " + " | ".join([_ci(rows[env]["no_subspace"])] * len(CLOSURE_SIZES))
                  + " |", ""]
    verdict = "supported" if all(varies) else ("partly supported" if any(varies) else "not supported")
    summary = ("Regret by n (mean); the paper's Theorem 3.11 says it depends on n through the sub-space's "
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
    Claim(6, "ablation", "Ablation: the paper's SEAPoT, each extension on its own, and the default",
          "Not a claim of the paper. The default differs from the paper's SEAPoT in several choices (see "
          "docs/paper.md); each is switched on alone from the paper's SEAPoT, and off alone from the default, "
          "and each row is paired with the agent it changes. Both also run with the exact source.",
          ("household",), _ablation_arms, _analyse_ablation, study=True, runs=10),
    Claim(7, "closure-size", "Regret as a function of n (section 3, Theorem 3.11)",
          "The regret SEAPoT accumulates depends on the step size n of the n-step closure.",
          ("household", "minecraft"), _closure_arms, _analyse_closure, study=True, runs=10),
)}


def get_claim(name: str) -> Claim:
    try:
        return CLAIMS[name]
    except KeyError:
        raise ConfigError(f"unknown experiment {name!r}; experiments: {', '.join(CLAIMS)}, all, claims, "
                          "studies") from None
