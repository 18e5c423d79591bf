"""The results folder: each finished run's file, and the lock that keeps one writer.

A finished job is `runs/<key>.json` (with the code fingerprint that made it); a stored run of
other code, or a damaged file, is run again. Every file is written atomically
(`seapot.files.atomic_write`), and only the parent process writes.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

from seapot.exceptions import SeapotError
from seapot import files
from seapot.run.cache import code_fingerprint
from seapot.run.jobs import Job


@contextlib.contextmanager
def lock_folder(folder: str | os.PathLike, what: str = "seapot"):
    """Hold an exclusive lock on `folder` (flock on its `.lock`) for the `with` block.

    Raises:
        FolderBusy: another process holds it; the message names its pid.
    """
    import fcntl

    path = Path(folder) / ".lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 64, 0).decode(errors="replace").split()[0]
            except (OSError, IndexError):
                holder = "?"
            raise FolderBusy(f"{folder} is in use by another {what} (pid {holder}); wait for it to "
                             "finish or give another folder") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing releases the lock (and a killed process's lock goes with it)


class FolderBusy(SeapotError):
    """Another process is writing the folder."""


def result_path(out_dir: str | os.PathLike, job: Job) -> Path:
    return Path(out_dir) / "runs" / f"{job.key}.json"


def load_result(out_dir: str | os.PathLike, job: Job) -> dict[str, Any] | None:
    """A finished job's stored result, or None (missing, unreadable, for other settings, or made
    by other code: its `code` is not this code's fingerprint)."""
    return _read_result(out_dir, job)[0]


def _read_result(out_dir: str | os.PathLike, job: Job) -> tuple[dict[str, Any] | None, str | None]:
    """(the stored result or None, what is wrong with a stored file that is damaged or None)."""
    path = result_path(out_dir, job)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as exc:
        return None, f"not readable JSON ({type(exc).__name__})"
    if not isinstance(data, dict) or data.get("key") != job.key:
        return None, "not this run's result"
    if data.get("code") != code_fingerprint():
        return None, None  # made by other code: run again, as always
    if not isinstance(data.get("rewards"), list) or len(data["rewards"]) != job.episodes:
        return None, "wrong number of episodes"
    return data, None


def _store(out_dir: str | os.PathLike, job: Job, result: dict[str, Any]) -> None:
    path = result_path(out_dir, job)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"job": dataclasses.asdict(job), **result, "code": code_fingerprint()}
    files.atomic_write(path, json.dumps(record, sort_keys=True))
