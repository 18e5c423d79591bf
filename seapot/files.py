"""Writing a file whole or not at all.

Results, caches and source knowledge are read again by later runs: a process killed in the
middle of a write must leave the old file or the new one, never a cut one. This module imports
nothing of seapot, so the agent core (`seapot.source`) and running (`seapot.run`) can
all use it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

TEMP_SUFFIX = ".tmp"  # atomic_write's temporary files: ".<name>.<random>.tmp" beside the file
_umask_value: int | None = None


def _umask() -> int:
    global _umask_value
    if _umask_value is None:
        try:  # Linux says it without changing it
            with open("/proc/self/status") as f:
                _umask_value = next(int(line.split()[1], 8) for line in f if line.startswith("Umask:"))
        except (OSError, StopIteration, ValueError, IndexError):
            _umask_value = os.umask(0o022)
            os.umask(_umask_value)
    return _umask_value


def atomic_write(path: str | os.PathLike, data: str | bytes | Callable[[str], None]) -> None:
    """Write a whole file or leave the old one: `data` (text, bytes, or a function that writes the
    file at the path it is given) goes to a temporary file of a unique name in the same folder,
    which is synced and renamed over `path`. A process killed at any point leaves `path` as it
    was or complete (and at worst a stale ".<name>.<random>.tmp" beside it), never cut; two
    processes writing the same file never share a temporary name. Every file of a results folder
    is written through this one function."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # as an ordinary new file (mkstemp's are private)
        if callable(data):
            os.close(fd)
            fd = -1
            data(tmp)
            fd = os.open(tmp, os.O_RDONLY)
        else:
            raw = data.encode() if isinstance(data, str) else data
            view = memoryview(raw)
            while view:
                view = view[os.write(fd, view):]
        os.fsync(fd)
        os.close(fd)
        fd = -1
        os.replace(tmp, path)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    try:  # the rename itself survives a crash of the machine
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError:
        pass


def remove_temporaries(folder: str | os.PathLike, pattern: str = f".*{TEMP_SUFFIX}") -> list[Path]:
    """Delete the temporary files that killed writers left in `folder` (not below it): those of
    `atomic_write` by default; only for a folder no one else is writing to (`lock_folder`)."""
    removed = []
    for tmp in Path(folder).glob(pattern):
        try:
            if tmp.is_file():
                tmp.unlink()
                removed.append(tmp)
        except OSError:
            pass
    return removed
