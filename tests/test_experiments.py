"""The experiment runner: promised files and columns, identical reruns, resume, pool and Dask."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from seapot.cli import main
from seapot.experiments.claims import CLAIMS, TASKS, Arm, MethodSpec, Options
from seapot.experiments.report import CSV_COLUMNS
from seapot.run.pool import run_jobs
from seapot.run.session import seeds as run_seeds

TINY = ["--runs", "2", "--episodes", "3", "--no-progress"]


def _jobs(runs=2, episodes=3, methods=("seapot", "rmax", "dyna-q")):
    opt = Options(runs=runs, episodes=episodes)
    return [job for m in methods for job in Arm("taxi-nav", TASKS[0], MethodSpec(m, m)).jobs(opt)]


def test_experiment_writes_csv_summary_figure_and_report(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["experiment", "task-difference", "--out", str(out), "--workers", "1", *TINY]) == 0
    printed = capsys.readouterr().out
    assert "claim 5 task-difference:" in printed and " s " in printed  # the time per claim
    with open(out / "rewards.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 3 * 5 * 2 * 3  # targets x methods x runs x episodes
    assert {r["target"] for r in rows} == {"T2", "T3", "T4"}
    summary = json.loads((out / "summary.json").read_text())
    s = summary["task-difference"]
    assert s["verdict"] in ("supported", "partly supported", "not supported")
    t2 = s["results"]["per_env"]["taxi-nav"]["T2"]
    gain = t2["gain"]["SEAPoT"]  # the paper's algorithm minus no transfer, paired by run
    assert {"mean", "low", "high", "wins", "losses", "p", "n"} <= set(gain) and gain["n"] == 2
    assert set(t2["gain"]) == {"SEAPoT", "SEAPoT, this project's extensions", "no sub-spaces (target model, planning)",
                               "model transfer"}
    assert isinstance(t2["delta_estimated"], int)
    deltas = [s["results"]["per_env"]["taxi-nav"][t]["delta"] for t in ("T4", "T3", "T2")]
    assert deltas == sorted(deltas) and deltas[0] < deltas[-1]
    assert (out / "figures" / "claim5-task-difference.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    assert "## Claim 5" in report and "Verdict" in report and "claim5-task-difference.png" in report
    import hashlib

    assert f"sha256 {hashlib.sha256((out / 'rewards.csv').read_bytes()).hexdigest()}" in report
    assert "seapot commit " in report and "code fingerprint" in report
    assert not list(out.glob(".*.tmp"))  # written through temporary files, none left behind
    claim_rows = (out / "claims" / "task-difference.csv").read_text()  # the claim's own rows, kept apart
    assert claim_rows == (out / "rewards.csv").read_text()


def test_same_seed_gives_identical_csv(tmp_path):
    for name in ("a", "b"):
        assert main(["experiment", "task-difference", "--out", str(tmp_path / name), "--workers", "1", *TINY]) == 0
    assert (tmp_path / "a" / "rewards.csv").read_bytes() == (tmp_path / "b" / "rewards.csv").read_bytes()
    assert main(["experiment", "task-difference", "--out", str(tmp_path / "c"), "--workers", "1", "--seed", "1",
                 *TINY]) == 0
    assert (tmp_path / "a" / "rewards.csv").read_bytes() != (tmp_path / "c" / "rewards.csv").read_bytes()


def test_resume_skips_finished_runs(tmp_path):
    jobs = _jobs()
    first = run_jobs(jobs, tmp_path, workers=1, progress=False)
    assert (first.ran, first.reused) == (len(jobs), 0)
    (tmp_path / "runs" / f"{jobs[0].key}.json").unlink()  # as if interrupted before this one finished
    again = run_jobs(jobs, tmp_path, workers=1, progress=False)
    assert (again.ran, again.reused) == (1, len(jobs) - 1)
    assert again.results[jobs[0].key]["rewards"] == first.results[jobs[0].key]["rewards"]


def test_process_pool_matches_one_process(tmp_path):
    jobs = _jobs()
    serial = run_jobs(jobs, tmp_path / "one", workers=1, progress=False)
    pooled = run_jobs(jobs, tmp_path / "pool", workers=2, progress=False)
    for job in jobs:
        assert pooled.results[job.key]["rewards"] == serial.results[job.key]["rewards"]


def test_methods_share_seeds_and_runs_differ():
    a, b = _jobs(methods=("seapot", "rmax"))[0], _jobs(methods=("seapot", "rmax"))[2]
    seeds = [run_seeds(j.load(), j.run, j.stream) for j in (a, b, _jobs()[1])]
    assert a.method != b.method and a.run == b.run and seeds[0] == seeds[1]
    assert seeds[0] != seeds[2]


def test_dask_local_cluster_runs_the_same_jobs(tmp_path):
    distributed = pytest.importorskip("distributed")
    jobs = _jobs(runs=2, episodes=2, methods=("seapot", "rmax"))
    serial = run_jobs(jobs, tmp_path / "one", workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        remote = run_jobs(jobs, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert remote.ran == len(jobs)
    for job in jobs:
        assert remote.results[job.key]["rewards"] == serial.results[job.key]["rewards"]


def test_every_claim_has_jobs_and_bad_names_fail(capsys):
    opt = Options(runs=1, episodes=1)
    for claim in CLAIMS.values():
        assert claim.jobs(opt)
    assert main(["experiment", "figure-9", "--out", "/tmp/unused"]) == 2
    assert "unknown experiment 'figure-9'" in capsys.readouterr().err
    assert main(["experiment", "baselines", "--envs", "castle", "--out", "/tmp/unused"]) == 2
    assert "unknown environment 'castle'" in capsys.readouterr().err


def test_baselines_claim_scores_final_policies(tmp_path):
    jobs = [j for j in CLAIMS["baselines"].jobs(Options(runs=1, episodes=1, envs=("taxi",)))]
    stats = run_jobs(jobs, tmp_path, workers=1, progress=False)
    finals = [stats.results[j.key]["final_policy_return"] for j in jobs]
    assert all(f is not None and np.isfinite(f) for f in finals)


def _synthetic(claim, opt, mean_of, started=None):
    """ClaimData with made-up rewards: each arm's runs all score `mean_of(label)` per episode."""
    from seapot.experiments.claims import ArmResult, ClaimData

    arms = []
    for arm in claim.all_arms(opt):
        m = mean_of(arm.method.label)
        rewards = np.full((opt.runs, opt.episodes), m) + np.arange(opt.runs)[:, None] * 0.1
        recs = [{"started": (started or {}).get(arm.method.label, {})} for _ in range(opt.runs)]
        arms.append(ArmResult(arm, rewards, np.ones_like(rewards, int), np.ones_like(rewards, bool),
                              np.full(opt.runs, m), recs))
    targets = {(a.arm.env, a.arm.target.name) for a in arms}
    return ClaimData(claim, opt, arms, {t: -32.0 for t in targets}, {t: 1 for t in targets})


def test_ablation_table_has_every_variant_and_the_subspaces_each_signal_started():
    from seapot.experiments.claims import ABLATION

    claim, opt = CLAIMS["ablation"], Options(runs=3, episodes=12)
    labels = [m.label for m in ABLATION]
    data = _synthetic(claim, opt, lambda lab: -400.0 if lab == labels[0] else -33.0,
                      started={labels[0]: {"bocpd": 6, "active": 30}})
    out = claim.analyse(data)
    rows = [line for line in out["table"] if line.startswith("| ")][1:]
    assert [r.split(" | ")[0][2:] for r in rows] == labels  # paper, each extension, each leave-one-out, default
    assert rows[0].endswith("| 6.0 / 0.0 / 30.0 / 0.0 |") and rows[-1].endswith("| 0.0 / 0.0 / 0.0 / 0.0 |")
    assert out["verdict"] == "measured" and "-399.9 per episode" in out["summary"]


def test_regret_by_n_is_optimal_times_episodes_minus_the_rewards():
    claim, opt = CLAIMS["closure-size"], Options(runs=3, episodes=10, envs=("household",))
    grows = _synthetic(claim, opt, lambda lab: -32.0 - 10 * int(lab.rsplit("= ", 1)[1]) if "= " in lab else -40.0)
    out = claim.analyse(grows)
    regret = out["per_env"]["household"]["regret"]
    assert regret["SEAPoT, n = 1"]["mean"] == pytest.approx(10 * 10 * 1 - 10 * 0.1, abs=1.0)
    assert regret["SEAPoT, n = 6"]["mean"] > regret["SEAPoT, n = 3"]["mean"] and out["verdict"] == "supported"
    flat = claim.analyse(_synthetic(claim, opt, lambda lab: -40.0))
    assert flat["verdict"] == "not supported"


def test_runs_record_the_subspaces_each_signal_started():
    from seapot.run.one_run import execute

    job = Arm("taxi-nav", TASKS[2], MethodSpec("SEAPoT", "seapot")).jobs(Options(runs=1, episodes=3))[0]
    record = execute(job)
    assert record.subspaces > 0 and sum(record.started.values()) == record.subspaces
    assert set(record.started) <= {"bocpd", "model", "active"}


def test_paired_statistics_read_runs_not_a_heavy_tailed_mean():
    from seapot.experiments.stats import ahead, behind, mean_ci, paired

    seapot = np.array([-300.0 + i for i in range(20)])
    rmax = seapot - 40.0
    rmax[0] = -8964.0  # one bad R-MAX run: a t interval of the mean difference crosses 0 without it
    c = paired(seapot, rmax)
    assert (c["wins"], c["losses"], c["ties"]) == (20, 0, 0) and c["p"] < 1e-5 and ahead(c) and not behind(c)
    assert c["median"] == pytest.approx(40.0) and c["worst"] == pytest.approx(40.0)
    mixed = paired(np.array([1.0, -1.0] * 10), np.zeros(20))
    assert not ahead(mixed) and not behind(mixed) and mixed["p"] == 1.0
    assert mean_ci(seapot - rmax)["low"] < paired(seapot, rmax)["low"]  # the bootstrap is not the t interval


def test_negative_transfer_is_claimed_only_where_runs_are_behind():
    """The old summary said "does not hurt" wherever an interval reached 0, also at a mean of -871."""
    claim, opt = CLAIMS["task-difference"], Options(runs=6, episodes=4)
    from seapot.experiments.claims import ArmResult, ClaimData

    def data(t2_seapot):
        arms = []
        for arm in claim.all_arms(opt):
            base = np.full((opt.runs, opt.episodes), -50.0)
            if arm.method.method != "rmax":
                base += 10.0 if arm.target.name != "T2" else 0.0
                if arm.target.name == "T2" and arm.method.label == "SEAPoT":
                    base = base + np.asarray(t2_seapot)[:, None]
            arms.append(ArmResult(arm, base, np.ones_like(base, int), np.ones_like(base, bool),
                                  np.full(opt.runs, np.nan), [{} for _ in range(opt.runs)]))
        targets = {(a.arm.env, a.arm.target.name) for a in arms}
        deltas = {("taxi-nav", "T4"): 2, ("taxi-nav", "T3"): 4, ("taxi-nav", "T2"): 40}
        return ClaimData(claim, opt, arms, {t: -10.0 for t in targets}, deltas, dict(deltas))

    behind_every_run = claim.analyse(data([-30.0, -31, -32, -33, -34, -35]))
    assert behind_every_run["checks"]["negative transfer on the farthest target (paired)"]
    assert "hurts the farthest" in behind_every_run["summary"] and behind_every_run["verdict"] == "supported"
    one_bad_run = claim.analyse(data([-900.0, 1, 2, 3, 4, 5]))  # the mean is far below 0, the runs are not
    assert not one_bad_run["checks"]["negative transfer on the farthest target (paired)"]
    assert "does not clearly hurt the farthest" in one_bad_run["summary"]


def test_claims_run_the_papers_algorithm_beside_the_default_and_no_subspace():
    from seapot.experiments.claims import DEFAULT, MODEL_TRANSFER, NO_SUBSPACE, SEAPOT

    assert SEAPOT.method == "seapot-paper" and DEFAULT.method == "seapot" and NO_SUBSPACE.method == "no_subspace"
    opt = Options(runs=1, episodes=1)
    for name, claim in CLAIMS.items():
        methods = {a.method.method for a in claim.all_arms(opt)}
        assert {"seapot-paper", "seapot", "no_subspace"} <= methods, name
        if claim.number in (1, 4, 5):
            assert MODEL_TRANSFER.method in methods, name
    explorers = {(dict(a.method.params).get("explorer", "rmax"), dict(a.method.params).get("n", 3))
                 for a in CLAIMS["exploration"].all_arms(opt) if a.method.method == "seapot-paper"}
    assert explorers == {(k, n) for k in ("rmax", "qlearning", "random", "epsilon_greedy") for n in (3, 6)}


def test_sources_are_exact_or_learned_and_the_ablation_has_both():
    for kind in ("exact", "learned"):
        opt = Options(runs=1, episodes=1, source=kind)
        for arm in CLAIMS["learning-improvement"].all_arms(opt):
            source = json.loads(arm.jobs(opt)[0].scenario).get("source", {})
            assert ("learn_episodes" in source) == (kind == "learned")
    opt = Options(runs=1, episodes=1)
    learned = [a for a in CLAIMS["ablation"].all_arms(opt) if a.source_kind == "learned"]
    assert {a.method.method for a in learned} == {"seapot-paper", "seapot"}
    assert all(json.loads(a.jobs(opt)[0].scenario)["source"]["learn_episodes"] >= 100 for a in learned)
    with pytest.raises(Exception, match="unknown source"):
        Options(source="oracle")


def test_estimated_task_difference_sees_the_far_target_as_farther():
    from seapot.experiments.claims import ESTIMATE_EPISODES, make_env, scenario
    from seapot.run.cache import source_knowledge
    from seapot.run.jobs import Job, canonical
    from seapot.task_difference import estimate_task_difference

    opt = Options(runs=1, episodes=1)
    job = Job(canonical(scenario("taxi-nav", TASKS[0], opt, source_kind="learned")), "seapot")
    source = source_knowledge(job.load())
    est = {t.name: estimate_task_difference(source, make_env("taxi-nav", t, opt), ESTIMATE_EPISODES,
                                            np.random.default_rng(5)).delta for t in TASKS}
    assert est["T2"] > est["T4"] > 0


def test_runs_of_other_code_are_run_again(tmp_path, monkeypatch):
    import seapot.run.cache as cache
    from seapot.run.store import result_path

    jobs = _jobs(runs=1, episodes=1, methods=("rmax",))
    assert run_jobs(jobs, tmp_path, workers=1, progress=False).ran == 1
    assert run_jobs(jobs, tmp_path, workers=1, progress=False).reused == 1
    monkeypatch.setattr(cache, "_fingerprint", "another-agent")
    again = run_jobs(jobs, tmp_path, workers=1, progress=False)
    assert (again.ran, again.reused) == (1, 0)
    assert json.loads(result_path(tmp_path, jobs[0]).read_text())["code"] == "another-agent"


def test_report_names_the_commit_and_a_modified_tree(monkeypatch):
    import subprocess

    from seapot.experiments import report

    code = report.code_version()
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                              cwd=report.Path(report.__file__).parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("no git checkout")
    assert code["commit"] == head and code["modified"] in (True, False)
    assert (code["diff"] is not None) == code["modified"]
    text = report.describe_code(code)
    assert head in text and ("modified (diff sha1" in text) == code["modified"]


@pytest.mark.parametrize("name", list(CLAIMS))
def test_every_claim_analyses_and_plots_its_arms(name, tmp_path):
    from seapot.experiments import report

    claim = CLAIMS[name]
    opt = Options(runs=3, episodes=6)
    data = _synthetic(claim, opt, lambda lab: -30.0 - len(lab) % 7)
    data.delta_estimated.update(data.delta)
    out = claim.analyse(data)
    assert out["verdict"] in ("supported", "partly supported", "not supported", "measured") and out["summary"]
    assert out["table"] and all(isinstance(line, str) for line in out["table"])
    summary = report.claim_summary(data, out, {"seconds": 1.0})
    json.dumps(summary)  # plain data
    report.plot_claim(data, out, tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_the_targets_optimum_is_computed_once_for_all_claims(monkeypatch, tmp_path):
    """Every claim reports the target's optimal return; one `all` computes it once per target
    (seconds each on the Minecraft-like house), whatever the source or method of the arm."""
    import seapot.run.cache as cache
    from seapot.experiments import claims

    calls = []
    real = cache.score_policy
    monkeypatch.setattr(cache, "score_policy", lambda job, *a, **k: calls.append(job) or real(job, *a, **k))
    monkeypatch.setattr(claims, "_OPTIMA", {})
    opt = Options(runs=1, episodes=1)
    exact = Arm("taxi", claims.TARGETS["taxi"], claims.SEAPOT).jobs(opt)[0]
    learned = Arm("taxi", claims.TARGETS["taxi"], claims.RMAX, source_kind="learned").jobs(opt)[0]
    other = Arm("taxi", claims.SOURCE, claims.SEAPOT).jobs(opt)[0]
    cache = str(tmp_path)
    first = claims._optimal_return(exact, cache)
    assert claims._optimal_return(learned, cache) == first
    assert len(calls) == 1
    claims._optimal_return(other, cache)
    assert len(calls) == 2


def test_quick_caps_only_the_minecraft_houses_steps():
    from seapot.commands.experiment import QUICK
    from seapot.experiments import claims

    opt = Options(env_max_steps=QUICK["env_max_steps"])
    assert claims.scenario("minecraft", claims.TARGETS["minecraft"], opt)["task"]["max_steps"] == 2000
    assert "max_steps" not in claims.scenario("taxi", claims.TARGETS["taxi"], opt)["task"]
    assert "max_steps" not in claims.scenario("minecraft", claims.TARGETS["minecraft"], Options())["task"]
