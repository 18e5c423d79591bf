"""The experiment runner: promised files and columns, identical reruns, resume, pool and Dask."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from seapot.cli import main
from seapot.experiments.claims import CLAIMS, TASKS, Arm, MethodSpec, Options
from seapot.experiments.report import CSV_COLUMNS
from seapot.harness import run_jobs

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
    assert len(rows) == 3 * 2 * 2 * 3  # targets x methods x runs x episodes
    assert {r["target"] for r in rows} == {"T2", "T3", "T4"}
    summary = json.loads((out / "summary.json").read_text())
    s = summary["task-difference"]
    assert s["verdict"] in ("supported", "partly supported", "not supported")
    t2 = s["results"]["per_env"]["taxi-nav"]["T2"]
    assert {"mean", "low", "high", "n"} <= set(t2["transfer_gain"]) and t2["transfer_gain"]["n"] == 2
    deltas = [s["results"]["per_env"]["taxi-nav"][t]["delta"] for t in ("T4", "T3", "T2")]
    assert deltas == sorted(deltas) and deltas[0] < deltas[-1]
    assert (out / "figures" / "claim5-task-difference.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    assert "## Claim 5" in report and "Verdict" in report and "claim5-task-difference.png" in report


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
    seeds = [j.load().seeds(j.run, j.stream) for j in (a, b, _jobs()[1])]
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
    grows = _synthetic(claim, opt, lambda lab: -32.0 - 10 * int(lab.rsplit("= ", 1)[1]))
    out = claim.analyse(grows)
    regret = out["per_env"]["household"]["regret"]
    assert regret["SEAPoT, n = 1"]["mean"] == pytest.approx(10 * 10 * 1 - 10 * 0.1, abs=1.0)
    assert regret["SEAPoT, n = 6"]["mean"] > regret["SEAPoT, n = 3"]["mean"] and out["verdict"] == "supported"
    flat = claim.analyse(_synthetic(claim, opt, lambda lab: -40.0))
    assert flat["verdict"] == "not supported"


def test_runs_record_the_subspaces_each_signal_started():
    from seapot.harness import execute

    job = Arm("taxi-nav", TASKS[2], MethodSpec("SEAPoT", "seapot")).jobs(Options(runs=1, episodes=3))[0]
    record = execute(job)
    assert record.subspaces > 0 and sum(record.started.values()) == record.subspaces
    assert set(record.started) <= {"bocpd", "model", "active"}
