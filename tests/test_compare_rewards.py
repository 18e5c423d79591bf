"""benchmarks/compare_rewards.py pairs one method's runs across two results (the figures
docs/experiments.md gives for R-MAX's refresh come from it)."""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEADER = "claim,env,target,method,run,episode,reward,steps,success\n"


def _rows(rewards):
    return "".join(f"c,house,t,R-MAX (no transfer),{run},{ep},{r},1,0\n"
                   for run, row in enumerate(rewards) for ep, r in enumerate(row))


def _compare(*args):
    return subprocess.run([sys.executable, str(ROOT / "benchmarks/compare_rewards.py"), *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)


def test_runs_are_paired_and_a_gzipped_file_reads_as_a_plain_one(tmp_path):
    before, after = tmp_path / "before.csv.gz", tmp_path / "after.csv"
    with gzip.open(before, "wt") as f:
        f.write(HEADER + _rows([[-10, -10, -10, -10]] * 6))
    after.write_text(HEADER + _rows([[-8, -8, -8, -8]] * 5 + [[-12, -12, -12, -12]]))
    out = _compare(before, after)
    assert out.returncode == 0, out.stderr
    line = next(x for x in out.stdout.splitlines() if x.startswith("c / house / t"))
    assert "-10.0" in line and " 5/6 " in line and "+1.3" in line  # mean of +2 x 5 and -2, 5 of 6 ahead


def test_bad_files_fail_clearly(tmp_path):
    good, junk = tmp_path / "good.csv", tmp_path / "junk.csv"
    good.write_text(HEADER + _rows([[-1]]))
    junk.write_text("a,b\n1,2\n")
    assert "not a rewards file" in _compare(good, junk).stderr
    assert "no such file" in _compare(good, tmp_path / "missing.csv").stderr
    assert "in both files" in _compare(good, good, "--method", "nobody").stderr
