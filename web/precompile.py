"""The viewer's agent moves at once on a cold numba cache: its kernels run as Python while a
second process compiles them.

On a fresh install numba has compiled nothing, and compiling what the viewer's agent uses took
15 s on 2 cores, with the house standing still. `Precompiler.start` (once per process) asks
numba's cache whether the kernels the viewer needs (`kernel_signatures.txt`) are there. When
they are, a background thread loads them (tens of milliseconds each, before the first detection
needs them). When they are not, every kernel runs as plain Python (`seapot.interpreted`: the
same numbers bit for bit, slower) and a child process (`python -m web.precompile --compile`)
compiles them into the shared cache, in the order of `PRIORITY` (the change's replanning
first: as Python it is the slowest); each kernel the child reports is loaded here and runs
compiled from then on.

`kernel_signatures.txt` lists each kernel with the argument types the viewer calls it with,
recorded by `python -m web.precompile --record` from a warm-up run of every viewer method on
a cold cache (so the kernels other kernels call are listed too; tests/test_interpreted.py
checks it is current). A kernel missing from it runs as Python until
the child ends, then compiles where it is first called, as before.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from seapot import files, interpreted

SIGNATURES = Path(__file__).with_name("kernel_signatures.txt")
# What the child compiles first: what a detected change runs (the replanning, whose Python is
# the slowest), then every step's kernels; the rest in the file's order.
PRIORITY = ("seapot.planning._ps_run", "seapot.planning._heap_push", "seapot.changepoint._kernels.update_one",
            "seapot.target_model._greedy", "seapot.target_model._observe_common", "seapot.target_model._verdict",
            "seapot.model._record_many",
            "seapot.subspace._bfs", "seapot.subspace._frontier", "seapot.explorers._assemble")
MAX_FILE_BYTES = 1 << 20


def read_entries(path: Path = SIGNATURES) -> list[tuple[str, str]]:
    """(kernel name, signature text) per line of the list ('#' lines are comments)."""
    if not path.is_file() or path.stat().st_size > MAX_FILE_BYTES:
        return []
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, text = line.partition("\t")
            out.append((name, text))
    return out


def ordered(entries: list[tuple[str, str]]) -> list[tuple[str, str]]:
    rank = {name: i for i, name in enumerate(PRIORITY)}
    return sorted(entries, key=lambda e: rank.get(e[0], len(rank)))  # stable: the rest keep their order


def compiled_entries() -> list[tuple[str, str]]:
    """(name, signature text) of every signature this process has compiled or loaded."""
    out = []
    for name, disp in interpreted.kernels().items():
        for sig in disp.signatures:
            text = interpreted.signature_text(sig)
            if "Literal[" not in text:  # a constant argument of a caller's: compiled with it
                out.append((name, text))
    return out


def record(path: Path = SIGNATURES, houses=("household", "minecraft")) -> list[tuple[str, str]]:
    """Warm up every viewer method on `houses` (in this process) and write what was compiled."""
    from seapot import registry
    from web.scenarios import resolve_scenario
    from web.warmup import _run

    for house in houses:
        scenario = resolve_scenario(house)
        for method in registry.method_names():
            try:
                _run(scenario, method, dict(scenario.params), 400)
            except Exception as exc:  # a method that cannot run here has nothing to record
                print(f"  {method} on {house}: {exc}", file=sys.stderr)
    entries = ordered(sorted(set(compiled_entries())))
    text = "# kernel<TAB>argument types: what the viewer compiles (python -m web.precompile --record)\n"
    text += "".join(f"{name}\t{sig}\n" for name, sig in entries)
    files.atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return entries


class Precompiler:
    """Compiled kernels for the viewer without waiting for them (see the module)."""

    def __init__(self, entries: list[tuple[str, str]] | None = None) -> None:
        self.entries = ordered(read_entries() if entries is None else entries)
        self.child: subprocess.Popen | None = None
        self.mode = "idle"  # idle, loading (warm cache), compiling (cold: Python meanwhile), done
        self.done = threading.Event()
        self.started_at: float | None = None
        self.seconds: float | None = None  # from start to every kernel compiled and loaded
        self._lock = threading.Lock()

    def start(self) -> str:
        """Begin (once); returns the mode. Never raises: whatever goes wrong, the kernels run
        compiled (compiling where they are first called, as without it)."""
        with self._lock:
            if self.mode != "idle":
                return self.mode
            self.started_at = time.perf_counter()
            try:
                return self._start()
            except BaseException:
                self._finish()
                raise

    def _start(self) -> str:
        if not self.entries:
            self._finish()
            return self.mode
        # The child first (it needs a second to start), then the question it answers anyway.
        try:
            self.child = subprocess.Popen([sys.executable, "-m", "web.precompile", "--compile"],
                                          stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True, env=_child_env())
            self.child.stdin.write("".join(f"{name}\t{text}\n" for name, text in self.entries))
            self.child.stdin.close()
        except OSError:
            self.child = None
        name, text = self.entries[-1]
        if interpreted.is_cached(name, text):  # the last one the child compiles: all are there
            self.mode = "loading"
            threading.Thread(target=self._load_all, name="kernel-load", daemon=True).start()
            return "loading"
        self.mode = "compiling"
        interpreted.interpret()
        threading.Thread(target=self._follow, name="kernel-compile", daemon=True).start()
        return "compiling"

    def _load_all(self) -> None:
        try:
            self._stop_child()  # not needed: everything is in the cache
            interpreted.compile_entries(self.entries, lambda name, ok: None)
        finally:
            self._finish()

    def _follow(self) -> None:
        """Load and restore each kernel the child reports; at its end, restore the rest."""
        try:
            by_name: dict[str, list[str]] = {}
            for name, text in self.entries:
                by_name.setdefault(name, []).append(text)
            left = {name: len(texts) for name, texts in by_name.items()}
            child = self.child
            if child is not None and child.stdout is not None:
                for line in child.stdout:
                    word, _, name = line.strip().partition(" ")
                    if word != "compiled" or name not in by_name:
                        continue
                    left[name] -= 1
                    if left[name] == 0:  # every signature of it is in the cache: load, then use it
                        interpreted.compile_entries([(name, t) for t in by_name[name]], lambda n, ok: None)
                        interpreted.restore([name])
                child.wait()
        finally:
            self._finish()

    def _finish(self) -> None:
        interpreted.restore()  # what the list missed compiles where it is called, as before
        self.seconds = time.perf_counter() - (self.started_at or time.perf_counter())
        self.mode = "done"
        self.done.set()

    def close(self) -> None:
        """Stop the child (its finished kernels stay in the cache) and run compiled again."""
        self._stop_child()
        if self.mode == "compiling":
            self.done.wait(10)

    def _stop_child(self) -> None:
        child = self.child
        if child is not None and child.poll() is None:
            child.terminate()
            try:
                child.wait(timeout=5)
            except subprocess.TimeoutExpired:
                child.kill()


def _child_env() -> dict:
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


_shared: Precompiler | None = None
atexit.register(lambda: _shared.close() if _shared is not None else None)  # leave no child behind
_shared_lock = threading.Lock()


def shared() -> Precompiler:
    """The process's one precompiler (started by the viewer's first run)."""
    global _shared
    with _shared_lock:
        if _shared is None:
            _shared = Precompiler()
        return _shared


def _compile_child() -> int:
    """The child: compile the entries on stdin (as the list's lines) into numba's cache, in
    that order, saying so per signature."""
    try:
        os.nice(10)  # behind the viewer and the visitor's browser: it only has to be done soon
    except (AttributeError, OSError):
        pass

    def say(name: str, ok: bool) -> None:
        print(f"{'compiled' if ok else 'failed'} {name}", flush=True)

    entries = []
    for line in sys.stdin.read(MAX_FILE_BYTES).splitlines():
        name, _, text = line.partition("\t")
        if name and text:
            entries.append((name, text))
    interpreted.compile_entries(entries, say)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv == ["--compile"]:
        return _compile_child()
    if argv == ["--record"]:  # on a cold cache of its own, so that callees are listed too
        import tempfile

        with tempfile.TemporaryDirectory(prefix="seapot-record-") as cache:
            return subprocess.run([sys.executable, "-m", "web.precompile", "--record-here"],
                                  env={**_child_env(), "NUMBA_CACHE_DIR": cache}).returncode
    if argv == ["--record-here"]:
        entries = record()
        print(f"wrote {SIGNATURES} ({len(entries)} signatures)")
        return 0
    print("usage: python -m web.precompile --record | --compile (entries on stdin)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
