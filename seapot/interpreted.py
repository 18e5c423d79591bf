"""The numba kernels run as plain Python until their compiled code is ready.

numba compiles a kernel on its first call, which on a cold cache makes a fresh install wait
(the viewer's agent stood still for 15 s). Every kernel here is also a plain Python function
(`dispatcher.py_func`) that gives the same numbers bit for bit: the kernels use IEEE arithmetic
in explicit loops (no reductions numpy would reorder, no fastmath), so whole runs interpreted
and compiled write identical events (tests/test_interpreted.py). `interpret()` points every
module's reference to a kernel at its Python function (so nested calls, which go through module
globals, are Python too); `restore()` points them back, kernel by kernel, once another process
has compiled them into the shared numba cache (`compile_entries`). The swap is safe at any
moment: either version returns the same values.
"""

from __future__ import annotations

import importlib
import sys
import threading
from typing import Callable, Iterable

KERNEL_MODULES = (
    "seapot.changepoint._kernels", "seapot.changepoint.offline", "seapot.planning", "seapot.model",
    "seapot.subspace", "seapot.target_model", "seapot.explorers", "seapot.rmax", "seapot.policy_evaluation",
    "seapot.baselines.dyna_q", "seapot.rmax_loop", "seapot.baselines.shaped_loop",
    "seapot.baselines.dyna_loop",
)
_SCANNED = ("seapot", "voxelhome", "web")  # modules whose references to kernels are swapped
_lock = threading.Lock()


def _is_dispatcher(value) -> bool:
    from numba.core.registry import CPUDispatcher

    return isinstance(value, CPUDispatcher)


def kernels() -> dict[str, object]:
    """Every kernel, as "module.name" -> its numba dispatcher (importing `KERNEL_MODULES`;
    read once, before any swap)."""
    with _table_lock:
        if not _TABLE:
            for name in KERNEL_MODULES:
                module = importlib.import_module(name)
                for attr, value in vars(module).items():
                    if _is_dispatcher(value) and value.py_func.__module__ == name:
                        _TABLE[f"{name}.{attr}"] = value
        return dict(_TABLE)


_TABLE: dict[str, object] = {}
_table_lock = threading.Lock()


def _swap(names: Iterable[str] | None, to_python: bool) -> int:
    """Rebind every scanned module's references to the named kernels; returns how many."""
    chosen = kernels()
    with _lock:
        if names is not None:
            wanted = set(names)
            chosen = {k: d for k, d in chosen.items() if k in wanted}
        old_new = {}
        for disp in chosen.values():
            if to_python:
                old_new[id(disp)] = disp.py_func
            else:
                old_new[id(disp.py_func)] = disp
        swapped = 0
        for mod_name, module in list(sys.modules.items()):
            if module is None or not mod_name.startswith(_SCANNED):
                continue
            space = vars(module)
            for attr, value in list(space.items()):
                new = old_new.get(id(value))
                if new is not None:
                    space[attr] = new
                    swapped += 1
        return swapped


def interpret(names: Iterable[str] | None = None) -> int:
    """Run the named kernels (all without `names`) as Python from now on.

    Should numba have to compile a kernel meanwhile (one the cache does not hold, say with
    argument types nobody listed), every kernel is restored first: numba types a kernel's
    callees by what its module names them, and a Python function there is no type."""
    _watch_compiles()
    return _swap(names, to_python=True)


_watching = False


def _watch_compiles() -> None:
    """Listen for numba starting a compile (once per process): then restore every kernel."""
    global _watching
    from numba.core import event

    class RestoreOnCompile(event.Listener):
        def on_start(self, e) -> None:
            if interpreted():
                _swap(None, to_python=False)

        def on_end(self, e) -> None:
            pass

    with _lock:
        if not _watching:
            event.register("numba:compile", RestoreOnCompile())
            _watching = True


def restore(names: Iterable[str] | None = None) -> int:
    """Run the named kernels (all without `names`) compiled again: each call finds its code in
    numba's cache, or compiles it."""
    return _swap(names, to_python=False)


def interpreted() -> set[str]:
    """The kernels that run as Python now."""
    return {name for name, disp in kernels().items()
            if vars(sys.modules[name.rsplit(".", 1)[0]])[name.rsplit(".", 1)[1]] is disp.py_func}


# -- what to compile, and compiling it -------------------------------------------------------------


def signature_text(sig) -> str:
    """A kernel signature (a tuple of numba types) as text `parse_signature` reads back."""
    return repr(tuple(sig))


def parse_signature(text: str) -> tuple:
    """The numba types of `signature_text` (evaluated among numba's type names only)."""
    from numba.core import types

    value = eval(text, {"__builtins__": {}}, dict(vars(types)))  # noqa: S307 - our own file, numba names only
    if not isinstance(value, tuple):
        raise ValueError(f"not a signature: {text!r}")
    return value


def compile_entries(entries: Iterable[tuple[str, str]], on_ready: Callable[[str, bool], None]) -> None:
    """Compile each (kernel name, signature text) into numba's cache, in order; `on_ready(name,
    ok)` after each (once compiled and saved, the kernel can be restored)."""
    table = kernels()
    for name, text in entries:
        ok = False
        disp = table.get(name)
        if disp is not None:
            try:
                disp.compile(parse_signature(text))
                ok = True
            except Exception:  # a stale entry: that kernel compiles where it is called
                ok = False
        on_ready(name, ok)


def is_cached(name: str, text: str) -> bool:
    """Whether numba's cache holds the kernel for this signature (without compiling it)."""
    disp = kernels().get(name)
    if disp is None:
        return False
    try:
        sig = parse_signature(text)
        if tuple(sig) in disp.overloads:
            return True
        return disp._cache.load_overload(sig, disp.targetctx) is not None  # numba's own probe
    except Exception:
        return False
