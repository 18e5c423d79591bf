"""Where numba keeps the compiled kernels, so that a read-only install imports and runs.

Many kernels use `@numba.njit(cache=True)`. numba looks for a cache folder when a kernel is
decorated, that is on import: `NUMBA_CACHE_DIR` if set, else `__pycache__` beside the source,
else its user-wide folder; if none is writable the import fails ("cannot cache function ...:
no locator available"). `configure()` runs before any kernel module is imported (from
`seapot/__init__.py`): it leaves a set `NUMBA_CACHE_DIR` and a writable package folder to
numba, and otherwise points numba at `$XDG_CACHE_HOME/seapot/numba` (`~/.cache/...`), or at
a per-user folder under the temporary directory when the home folder is read-only too.
"""

from __future__ import annotations

import os
import tempfile
from typing import Callable

PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__))


def writable(path: str) -> bool:
    """Whether a file can be made in `path` (creating it if need be), as numba itself checks."""
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def user_cache_dirs() -> list[str]:
    """Candidate cache folders outside the package, best first."""
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return [os.path.join(home, "seapot", "numba"),
            os.path.join(tempfile.gettempdir(), f"seapot-numba-{uid}")]


def choose_cache_dir(package_dir: str = PACKAGE_DIR,
                     can_write: Callable[[str], bool] = writable) -> str | None:
    """The cache folder numba should use, or None to leave numba's own choice.

    None when `NUMBA_CACHE_DIR` is set (numba honours it) or the package folder is writable
    (numba caches beside the source, as in a checkout).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if can_write(os.path.join(package_dir, "__pycache__")):
        return None
    for path in user_cache_dirs():
        if can_write(path):
            return path
    return None  # nowhere to write: numba's own error says so


def configure() -> str | None:
    """Point numba at `choose_cache_dir()`'s folder, if any; returns it."""
    path = choose_cache_dir()
    if path is not None:
        os.environ["NUMBA_CACHE_DIR"] = path  # for numba, if not imported yet, and children
        import numba

        numba.config.CACHE_DIR = path  # if it was
    return path
