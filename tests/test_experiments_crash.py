"""Experiments never lose a result: killed at any write, damaged files, a second experiment into
the same folder, and a killed parent's pool workers.

The claims are the smallest that run every write: learning-improvement and jump-start (which
reuses claim 1's runs) on the taxi house, 2 runs x 2 episodes, in this process.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from seapot import files
from seapot.run import store as run_store
from seapot.run.jobs import Job
from seapot.cli import main

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--runs", "2", "--episodes", "2", "--envs", "taxi", "--workers", "1", "--no-progress"]
ONE, TWO = "learning-improvement", "jump-start"


def experiment(name: str, out: Path, *extra: str) -> int:
    return main(["experiment", name, "--out", str(out), *SMALL, *extra])


@pytest.fixture(scope="module")
def ref(tmp_path_factory) -> dict[str, Path]:
    """Uninterrupted runs: claim 1 alone, then claims 1 and 2 (the same folder, copied between)."""
    base = tmp_path_factory.mktemp("ref")
    assert experiment(ONE, base / "one") == 0
    shutil.copytree(base / "one", base / "both")
    assert experiment(TWO, base / "both") == 0
    return {"one": base / "one", "both": base / "both"}


def copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "out"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns(".lock"))
    return dst


def _rows(path: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO(path.read_text())))


def _claims_in_csv(path: Path) -> set[str]:
    return {r[0] for r in _rows(path)[1:]}


def _without_timing(summary: dict) -> dict:
    return {name: {k: v for k, v in s.items() if k != "timing"} for name, s in summary.items()}


def assert_consistent(out: Path) -> None:
    """summary.json lists exactly the claims rewards.csv has rows of; no temporary file is left."""
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == _claims_in_csv(out / "rewards.csv")
    assert not [p for p in out.rglob("*.tmp")], "temporary files left behind"


def assert_same(out: Path, ref: Path) -> None:
    """The same results as the uninterrupted run: CSVs byte for byte, summaries but for the time."""
    assert_consistent(out)
    assert (out / "rewards.csv").read_bytes() == (ref / "rewards.csv").read_bytes()
    csvs = sorted(p.name for p in (ref / "claims").glob("*.csv"))
    assert sorted(p.name for p in (out / "claims").glob("*.csv")) == csvs
    for name in csvs:
        assert (out / "claims" / name).read_bytes() == (ref / "claims" / name).read_bytes(), name
    got, want = (json.loads((d / "summary.json").read_text()) for d in (out, ref))
    assert _without_timing(got) == _without_timing(want)
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(p.name for p in (ref / "runs").iterdir())
    assert (out / "report.md").is_file() and (out / "figures").is_dir()


# ---- killed at each write ------------------------------------------------------------------


class Killed(BaseException):
    """The process died here (a BaseException: nothing on the way catches it)."""


def _content(data) -> bytes:
    if callable(data):
        fd, tmp = tempfile.mkstemp()
        os.close(fd)
        try:
            data(tmp)
            return Path(tmp).read_bytes()
        finally:
            os.unlink(tmp)
    return data.encode() if isinstance(data, str) else data


def kill_at(monkeypatch, n: int, inside: bool) -> list[str]:
    """Die at the n-th file write: inside it (half of its temporary file written) or right after it."""
    real, written = files.atomic_write, []

    def write(path, data):
        written.append(Path(path).name)
        if len(written) - 1 == n:
            if inside:
                raw = _content(data)
                fd, _ = tempfile.mkstemp(prefix=f".{Path(path).name}.", suffix=".tmp", dir=Path(path).parent)
                os.write(fd, raw[: len(raw) // 2])
                os.close(fd)
                raise Killed(path)
            real(path, data)
            raise Killed(path)
        real(path, data)

    monkeypatch.setattr(files, "atomic_write", write)
    return written


def count_writes(monkeypatch, name: str, out: Path) -> list[str]:
    written = kill_at(monkeypatch, 10**9, True)
    assert experiment(name, out) == 0
    monkeypatch.undo()
    return list(written)


def test_a_claim_killed_at_any_write_and_run_again_gives_the_uninterrupted_bytes(ref, tmp_path, monkeypatch,
                                                                               capsys):
    """Claim 2 after claim 1, killed inside or after each of its writes (figure, record, CSV,
    rewards.csv, summary.json, report.md), then run again: the uninterrupted run's bytes."""
    writes = count_writes(monkeypatch, TWO, copy(ref["one"], tmp_path / "count"))
    assert {"rewards.csv", "summary.json", "report.md", f"{TWO}.csv", f"{TWO}.json"} <= set(writes)
    for n in range(len(writes)):
        for inside in (True, False):
            out = copy(ref["one"], tmp_path / f"{n}-{inside}")
            kill_at(monkeypatch, n, inside)
            with pytest.raises(Killed):
                experiment(TWO, out)
            monkeypatch.undo()
            assert (out / "rewards.csv").read_bytes() == (ref["one"] / "rewards.csv").read_bytes() or \
                (out / "rewards.csv").read_bytes() == (ref["both"] / "rewards.csv").read_bytes()  # never cut
            assert experiment(TWO, out) == 0, (n, writes[n], inside)
            assert_same(out, ref["both"])
    assert "Traceback" not in capsys.readouterr().err


def test_killed_then_another_claim_run_keeps_every_claim_whole(ref, tmp_path, monkeypatch):
    """Killed in claim 2's writes, then claim 1 is run (not 2): claim 1 is whole, and claim 2 is
    whole (rebuilt from its stored runs once its record was written) or absent, never half."""
    writes = count_writes(monkeypatch, TWO, copy(ref["one"], tmp_path / "count"))
    record = writes.index(f"{TWO}.json")
    for n in range(len(writes)):
        out = copy(ref["one"], tmp_path / str(n))
        kill_at(monkeypatch, n, True)
        with pytest.raises(Killed):
            experiment(TWO, out)
        monkeypatch.undo()
        assert experiment(ONE, out) == 0
        assert_same(out, ref["both"] if n > record else ref["one"])


def test_a_first_claim_killed_in_its_runs_and_records_resumes_to_the_same_bytes(ref, tmp_path, monkeypatch):
    writes = count_writes(monkeypatch, ONE, tmp_path / "count")
    runs = [i for i, w in enumerate(writes) if w.endswith(".json") and len(w) == 25]  # runs/<20 hex>.json
    picks = {runs[0], runs[-1], writes.index(f"{ONE}.json"), writes.index(f"{ONE}.csv"),
             writes.index("rewards.csv")}
    for n in sorted(picks):
        out = tmp_path / f"k{n}"
        kill_at(monkeypatch, n, True)
        with pytest.raises(Killed):
            experiment(ONE, out)
        monkeypatch.undo()
        assert experiment(ONE, out) == 0, (n, writes[n])
        assert_same(out, ref["one"])


KILLER = """
import os, sys
from pathlib import Path
from seapot import files
from seapot.cli import main

real, target = files.atomic_write, sys.argv[1]

def write(path, data):
    if Path(path).name == target:  # die inside this write: half of its temporary file written
        def half(tmp):
            raw = data.encode() if isinstance(data, str) else data
            with open(tmp, "wb") as f:
                f.write(raw[: len(raw) // 2])
                f.flush()
            os._exit(137)
        return real(path, half)
    return real(path, data)

files.atomic_write = write
sys.exit(main(sys.argv[2:]))
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def test_killed_by_the_system_inside_the_write_of_rewards_csv(ref, tmp_path):
    """Audit: claim 1, then claim 2 killed (os._exit, no clean-up at all) inside its write of
    rewards.csv; run again, claim 1's rows are there and summary.json agrees with the CSV."""
    out = copy(ref["one"], tmp_path)
    p = subprocess.run([sys.executable, "-c", KILLER, "rewards.csv", "experiment", TWO, "--out", str(out), *SMALL],
                       env=_env(), capture_output=True, text=True, timeout=300)
    assert p.returncode == 137, p.stderr
    assert list(out.glob(".rewards.csv.*.tmp"))  # the half-written temporary file, as the kill left it
    assert (out / "rewards.csv").read_bytes() == (ref["one"] / "rewards.csv").read_bytes()
    assert experiment(TWO, out) == 0
    assert_same(out, ref["both"])


# ---- damaged files -------------------------------------------------------------------------


@pytest.mark.parametrize("damage", ["empty", "header only"])
def test_rerunning_one_claim_never_drops_another_s_rows(ref, tmp_path, damage):
    """Audit: rewards.csv as a write killed part-way (or a crash after an unsynced rename) left it;
    running claim 2 must keep claim 1's rows, and summary.json must list what the CSV holds."""
    out = copy(ref["one"], tmp_path)
    (out / "rewards.csv").write_text("" if damage == "empty" else ",".join(_rows(out / "rewards.csv")[0]) + "\n")
    assert experiment(TWO, out) == 0
    assert_same(out, ref["both"])


def cut_mid_row(b: bytes) -> bytes:
    """The file cut inside its last row's fourth field (as a write killed part-way leaves it)."""
    start = b.rstrip(b"\n").rfind(b"\n") + 1
    return b[: start + len(b",".join(b[start:].split(b",")[:4])) - 2]


DAMAGES = {
    "rewards.csv cut mid-row": ("rewards.csv", cut_mid_row, "cut mid-row"),
    "rewards.csv wrong columns": ("rewards.csv", lambda b: b.replace(b"reward,steps", b"reward", 1), "columns"),
    "summary.json not JSON": ("summary.json", lambda b: b[: len(b) // 2], "summary.json: damaged"),
    "claim CSV cut mid-row": (f"claims/{ONE}.csv", cut_mid_row, "rebuilding claim"),
    "claim CSV other rows": (f"claims/{ONE}.csv", lambda b: b.replace(b",0,0,", b",0,0,1", 1), "rebuilding claim"),
    "claim CSV missing": (f"claims/{ONE}.csv", None, "missing"),
}


@pytest.mark.parametrize("case", list(DAMAGES))
def test_a_damaged_file_is_said_in_one_line_and_rebuilt(ref, tmp_path, capsys, case):
    """Audit: a CSV cut mid-row gave an IndexError after all the compute. Now each damage is one
    line, no traceback, and the outputs are the uninterrupted run's."""
    rel, cut, said = DAMAGES[case]
    out = copy(ref["one"], tmp_path)
    path = out / rel
    if cut is None:
        path.unlink()
    else:
        path.write_bytes(cut(path.read_bytes()))
    capsys.readouterr()
    assert experiment(TWO, out) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if said in line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert_same(out, ref["both"])


def test_a_damaged_claim_record_is_said_and_left_out_until_run_again(ref, tmp_path, capsys):
    out = copy(ref["both"], tmp_path)
    record = out / "claims" / f"{ONE}.json"
    record.write_text(record.read_text()[:100])
    capsys.readouterr()
    assert experiment(TWO, out) == 0
    err = capsys.readouterr().err
    assert len([line for line in err.splitlines() if f"{ONE}.json: damaged" in line]) == 1, err
    assert_consistent(out)
    assert _claims_in_csv(out / "rewards.csv") == {TWO}
    assert experiment(ONE, out) == 0  # its stored runs are reused
    assert_same(out, ref["both"])


def test_a_damaged_stored_run_is_said_and_run_again(ref, tmp_path, capsys):
    out = copy(ref["one"], tmp_path)
    run = sorted((out / "runs").iterdir())[0]
    run.write_text(run.read_text()[:50])
    capsys.readouterr()
    assert experiment(ONE, out) == 0
    captured = capsys.readouterr()
    assert "1 stored run(s) damaged, running them again" in captured.err and "1 runs done" in captured.out
    assert_same(out, ref["one"])


def test_a_folder_of_the_older_layout_keeps_its_claims(ref, tmp_path):
    """rewards.csv and summary.json of an older seapot (no claims/): claim 2 keeps claim 1's rows."""
    out = copy(ref["one"], tmp_path)
    shutil.rmtree(out / "claims")
    assert experiment(TWO, out) == 0
    assert_consistent(out)
    assert (out / "rewards.csv").read_bytes() == (ref["both"] / "rewards.csv").read_bytes()


def test_a_second_run_gives_byte_identical_csvs(ref, tmp_path):
    out = copy(ref["both"], tmp_path)
    assert experiment(TWO, out) == 0
    assert_same(out, ref["both"])  # the CSVs byte for byte (the records differ only in their time)


# ---- two experiments into one folder -------------------------------------------------------


def test_concurrent_writes_of_one_run_never_share_a_temporary_file(tmp_path):
    """Audit: two runs into one --out crashed on a shared runs/<key>.tmp."""
    job = Job.of({"name": "x"}, "rmax")
    result = {"key": job.key, "rewards": [1.0] * 2000}
    errors = []

    def store():
        try:
            for _ in range(150):
                run_store._store(tmp_path, job, result)
        except Exception as exc:  # noqa: BLE001 - what the old shared name raised
            errors.append(exc)

    threads = [threading.Thread(target=store) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:1]
    assert json.loads(run_store.result_path(tmp_path, job).read_text())["key"] == job.key
    assert not list((tmp_path / "runs").glob("*.tmp"))


def test_a_second_experiment_into_a_locked_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".lock", "a+") as holder:  # another experiment's lock, as flock sees it
        fcntl.flock(holder, fcntl.LOCK_EX | fcntl.LOCK_NB)
        holder.write("4242\n")
        holder.flush()
        assert experiment(ONE, out) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("seapot experiment: error: ") and "in use by another seapot experiment (pid 4242)" in err
    assert len(err.splitlines()) == 1
    assert not (out / "runs").exists()  # refused before anything ran


def test_two_experiments_started_together_one_runs_one_is_refused(tmp_path, capsys):
    """Audit: two experiments into one --out. The second (here in this process, started while the
    first holds the folder) is refused in one line with exit code 2; the first finishes whole."""
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "seapot.cli", "experiment", ONE, "--out", str(out), *SMALL],
                             env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and first.poll() is None:
            if (out / ".lock").exists():
                with open(out / ".lock") as f:
                    try:
                        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                        fcntl.flock(f, fcntl.LOCK_UN)
                    except BlockingIOError:
                        break
            elif (out / "runs").exists():
                break  # a first experiment that takes no lock
            time.sleep(0.02)
        assert first.poll() is None, "the first experiment ended before the second started"
        capsys.readouterr()
        second = experiment(ONE, out)
        err = capsys.readouterr().err
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second == 2, err
    assert err.startswith("seapot experiment: error: ") and len(err.strip().splitlines()) == 1, err
    assert f"in use by another seapot experiment (pid {first.pid})" in err
    assert_consistent(out)
    assert _claims_in_csv(out / "rewards.csv") == {ONE}


# ---- a killed parent's pool ----------------------------------------------------------------


def _children(pid: int) -> dict[int, str]:
    """Descendants of pid: {pid: command line}, from /proc."""
    parents: dict[int, int] = {}
    cmd: dict[int, str] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                parents[int(d.name)] = int(stat[stat.rindex(")") + 2:].split()[1])
                cmd[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except (OSError, ValueError):
                pass
    found, frontier = {}, [pid]
    while frontier:
        p = frontier.pop()
        for c, pp in parents.items():
            if pp == p and c not in found:
                found[c] = cmd.get(c, "")
                frontier.append(c)
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] not in "ZX"  # a zombie has ended


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_no_worker_outlives_a_killed_parent(tmp_path):
    """Audit: kill -9 of the experiment left its pool workers and the resource tracker running."""
    out = tmp_path / "out"
    parent = subprocess.Popen([sys.executable, "-m", "seapot.cli", "experiment", ONE, "--out", str(out), "--runs", "4",
                               "--episodes", "30", "--envs", "taxi", "--workers", "2", "--no-progress"],
                              env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids: dict[int, str] = {}
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and parent.poll() is None:
            kids = _children(parent.pid)
            workers = [c for c in kids.values() if "spawn_main" in c]
            if len(workers) >= 2 and any("resource_tracker" in c for c in kids.values()):
                break
            time.sleep(0.1)
        assert parent.poll() is None, "the experiment ended before its pool could be killed"
        time.sleep(0.5)
        kids = _children(parent.pid)
        assert len([c for c in kids.values() if "spawn_main" in c]) >= 2, kids
        assert any("resource_tracker" in c for c in kids.values()), kids
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(p) for p in kids):
            time.sleep(0.1)
        left = {p: c for p, c in kids.items() if _alive(p)}
        assert not left, f"still running after the parent was killed: {left}"
    finally:
        if parent.poll() is None:
            parent.kill()
        for p in kids:  # what the test started, should it have outlived its parent
            if _alive(p):
                try:
                    os.kill(p, 9)
                except OSError:
                    pass
