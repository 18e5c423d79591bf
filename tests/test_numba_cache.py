"""numba's cache: NUMBA_CACHE_DIR is honoured and a read-only install imports and runs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from seapot import numba_cache

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# A small run through a cached kernel (the closure's BFS).
PROGRAM = textwrap.dedent("""
    import numpy as np, seapot, os
    from seapot.subspace import Reachability, closure
    nxt = np.array([[[1]], [[2]], [[2]]])
    print(closure(Reachability.from_model(nxt, np.ones_like(nxt)), 0, 2, np.array([0])).tolist())
    print(os.environ.get("NUMBA_CACHE_DIR", ""))
""")


def test_the_cache_dir_is_chosen_only_when_the_package_cannot_hold_it(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    pkg = str(tmp_path / "pkg")
    assert numba_cache.choose_cache_dir(pkg, lambda p: True) is None  # numba's own, beside the source
    read_only_tree = lambda p: not p.startswith(pkg)  # noqa: E731
    assert numba_cache.choose_cache_dir(pkg, read_only_tree) == str(tmp_path / "xdg" / "seapot" / "numba")
    only_tmp = lambda p: p.startswith(numba_cache.user_cache_dirs()[1])  # noqa: E731
    assert numba_cache.choose_cache_dir(pkg, only_tmp) == numba_cache.user_cache_dirs()[1]
    assert numba_cache.choose_cache_dir(pkg, lambda p: False) is None
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert numba_cache.choose_cache_dir(pkg, read_only_tree) is None  # numba honours it


def _run(env, cwd):
    return subprocess.run([sys.executable, "-c", PROGRAM], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def _cached_files(path):
    return [f for _, _, files in os.walk(path) for f in files if f.endswith((".nbi", ".nbc"))]


def test_numba_cache_dir_is_honoured(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": ROOT}
    out = _run(env, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[0] == "[0, 1, 2]"
    assert _cached_files(tmp_path / "cache")


@pytest.fixture
def read_only_copy(tmp_path):
    """A copy of seapot and voxelhome on a read-only bind mount (needs mount rights)."""
    tree = tmp_path / "tree"
    for pkg in ("seapot", "voxelhome"):
        shutil.copytree(os.path.join(ROOT, pkg), tree / pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
    ok = subprocess.run(["mount", "--bind", str(tree), str(tree)], capture_output=True).returncode == 0
    ok = ok and subprocess.run(["mount", "-o", "remount,bind,ro", str(tree)],
                               capture_output=True).returncode == 0
    if not ok:
        subprocess.run(["umount", str(tree)], capture_output=True)
        pytest.skip("no rights to make a read-only bind mount here")
    yield tree
    subprocess.run(["umount", str(tree)], check=True)


def test_a_read_only_install_imports_and_runs(read_only_copy, tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    env.update(PYTHONPATH=str(read_only_copy), HOME=str(tmp_path / "home"))
    out = _run(env, tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split("\n")
    assert lines[0] == "[0, 1, 2]" and lines[1] == str(tmp_path / "home" / ".cache" / "seapot" / "numba")
    assert _cached_files(lines[1]) and not _cached_files(read_only_copy)
    assert "NumbaWarning" not in out.stderr


def test_a_read_only_home_too_falls_back_to_the_temporary_folder(read_only_copy, tmp_path):
    # numba alone fails to import here: neither the tree nor ~/.cache/numba can be written.
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    (tmp_path / "tmp").mkdir()
    env.update(PYTHONPATH=str(read_only_copy), HOME=str(read_only_copy), TMPDIR=str(tmp_path / "tmp"))
    out = _run(env, tmp_path)
    assert out.returncode == 0, out.stderr
    cache = out.stdout.split("\n")[1]
    assert cache.startswith(str(tmp_path / "tmp")) and _cached_files(cache)
