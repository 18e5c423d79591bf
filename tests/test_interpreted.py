"""Kernels as Python until compiled (seapot.interpreted, web.precompile): the same runs bit for
bit, nothing compiled meanwhile, every reference restored, and the viewer's list current."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from seapot import interpreted
from seapot.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]


def _run(scenario: str, out: Path, *extra: str) -> None:
    assert cli(["run", str(ROOT / "scenarios" / scenario), "--quick", "--no-progress", "--out", str(out),
                *extra]) == 0


@pytest.mark.parametrize("scenario", ["03_household_blocked_doorway.toml", "06_two_changes.toml"])
def test_a_run_with_its_kernels_as_python_writes_what_the_compiled_run_writes(tmp_path, scenario):
    _run(scenario, tmp_path / "compiled", "--set", "run.episodes=2")
    assert interpreted.interpret() > 0
    try:
        assert "seapot.planning._ps_run" in interpreted.interpreted()
        _run(scenario, tmp_path / "python", "--set", "run.episodes=2")
    finally:
        interpreted.restore()
    assert interpreted.interpreted() == set()
    events = (tmp_path / "compiled" / "events.jsonl").read_bytes()
    assert b"local_policy_solved" in events
    assert (tmp_path / "python" / "events.jsonl").read_bytes() == events
    assert (tmp_path / "python" / "results.json").read_bytes() == (tmp_path / "compiled" / "results.json").read_bytes()


def _child(code: str, cache: Path) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_as_python_a_run_with_a_detected_change_compiles_no_kernel(tmp_path):
    out = _child(f"""
        from seapot import interpreted
        from seapot.cli import main
        interpreted.interpret()
        main(["run", "scenarios/03_household_blocked_doorway.toml", "--quick", "--no-progress",
              "--out", {str(tmp_path / 'run')!r}, "--set", "run.episodes=1"])
        print("COMPILED", sum(len(d.signatures) for d in interpreted.kernels().values()))
    """, tmp_path / "numba")
    assert "COMPILED 0" in out
    assert b"change_detected" in (tmp_path / "run" / "events.jsonl").read_bytes()
    assert not any(p.suffix in (".nbi", ".nbc") for p in (tmp_path / "numba").rglob("*"))


def test_every_reference_to_a_kernel_is_swapped_and_swapped_back():
    import seapot.planning
    import seapot.target_model

    disp = seapot.planning.q_state
    assert interpreted.interpret(["seapot.planning.q_state"]) >= 1
    try:
        assert seapot.planning.q_state is disp.py_func
        assert seapot.target_model.planning.q_state is disp.py_func  # through the module, as kernels call it
        assert interpreted.interpreted() == {"seapot.planning.q_state"}
    finally:
        interpreted.restore()
    assert seapot.planning.q_state is disp
    assert interpreted.interpreted() == set()


def test_signatures_read_back_and_nothing_else_is_evaluated():
    import numpy as np

    from seapot.planning import q_state

    q_state(np.zeros((2, 1, 1), np.int32), np.zeros((2, 1, 1)), np.zeros((2, 1)), np.zeros(2), 0, 0.9)
    sig = q_state.signatures[0]
    assert interpreted.parse_signature(interpreted.signature_text(sig)) == tuple(sig)
    with pytest.raises(Exception):
        interpreted.parse_signature("__import__('os').system('true')")
    with pytest.raises(ValueError, match="not a signature"):
        interpreted.parse_signature("int64")


def test_the_viewer_list_holds_what_its_default_run_compiles(tmp_path):
    # In its own process (this one has compiled for other tests), on a cold cache (as recorded).
    out = _child("""
        from web import precompile, warmup
        from web.scenarios import resolve_scenario
        scenario = resolve_scenario("household")
        warmup._run(scenario, scenario.method, dict(scenario.params), 400)
        missing = set(precompile.compiled_entries()) - set(precompile.read_entries())
        print("MISSING", sorted(missing))
    """, tmp_path / "numba")
    assert "MISSING []" in out, f"{out}\nrun: python -m web.precompile --record"


def test_the_child_compiles_into_the_cache_and_each_kernel_is_restored_as_it_lands(tmp_path):
    out = _child("""
        import numpy as np
        from seapot import interpreted
        from seapot.planning import q_state
        from web.precompile import Precompiler
        q_state(np.zeros((2, 1, 1), np.int32), np.zeros((2, 1, 1)), np.zeros((2, 1)), np.zeros(2), 0, 0.9)
        entries = [("seapot.planning.q_state", interpreted.signature_text(q_state.signatures[0]))]
        print("LOADED", Precompiler(entries).start())  # compiled in this process: in the cache too
    """, tmp_path / "warm")
    assert "LOADED loading" in out
    out = _child("""
        import time
        import seapot.planning
        from seapot import interpreted
        from web import precompile
        wanted = ("seapot.planning.q_state", "seapot.planning._ps_run")
        entries = [e for e in precompile.read_entries() if e[0] in wanted]
        entries.sort(key=lambda e: wanted.index(e[0]))
        pre = precompile.Precompiler(entries)
        pre.entries = entries  # q_state first, then the slow one
        print("MODE", pre.start(), seapot.planning.q_state is interpreted.kernels()["seapot.planning.q_state"].py_func)
        disp = interpreted.kernels()["seapot.planning.q_state"]
        t = time.time()
        while seapot.planning.q_state is not disp and time.time() - t < 120:
            time.sleep(0.01)
        print("EARLY", seapot.planning.q_state is disp, pre.done.is_set())  # before the child is done
        assert pre.done.wait(120)
        print("AFTER", pre.mode, seapot.planning.q_state is disp, len(disp.signatures), interpreted.interpreted())
        print("CACHED", interpreted.is_cached(*entries[0]))
    """, tmp_path / "cold")
    assert "MODE compiling True" in out  # cold: Python at once
    assert "EARLY True False" in out  # each kernel runs compiled as soon as the child has it
    assert "AFTER done True 1 set()" in out  # loaded from what the child compiled, then restored
    assert "CACHED True" in out


def test_the_child_compiles_what_a_detection_runs_first():
    from web.precompile import PRIORITY, ordered, read_entries

    names = [name for name, _ in ordered(read_entries())]
    assert names[0] == "seapot.planning._ps_run" == PRIORITY[0]
    assert sorted(names) == sorted(name for name, _ in read_entries())  # reordered, nothing lost


def test_every_module_with_kernels_is_listed():
    found = set()
    for path in (ROOT / "seapot").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        if any(line.lstrip().startswith(("@numba.njit", "@njit")) for line in text.splitlines()):
            found.add(".".join(path.relative_to(ROOT).with_suffix("").parts))
    assert found == set(interpreted.KERNEL_MODULES)


def test_a_kernel_numba_must_compile_meanwhile_finds_its_callees_compiled(tmp_path):
    out = _child("""
        import numpy as np
        from seapot import interpreted
        import seapot.target_model as tm
        interpreted.interpret()
        interpreted.restore(["seapot.target_model._greedy"])  # its callee q_state is still Python
        S = 3
        print("GOT", tm._greedy(np.zeros((S, 2, 1), np.int64), np.zeros((S, 2, 1)), np.zeros((S, 2)),
                                np.zeros(S), 0, 0.9, 1, 0.0))  # argument types nobody compiled: numba compiles
        print("LEFT", interpreted.interpreted())
    """, tmp_path / "numba")
    assert "GOT (1, 1)" in out and "LEFT set()" in out
