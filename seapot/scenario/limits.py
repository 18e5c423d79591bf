"""Every bound a scenario's inputs are held to, in one place, and the helpers that apply them.

A scenario file, and what it names, is input from anyone: each is bounded before it is read.
`read_regular` reads a file only if it is a regular file no larger than its limit (checked
with `fstat` on the opened descriptor, so a FIFO never blocks and a device is never read),
reading at most limit + 1 bytes. The limits a run must stay within (`QUICK_*`, planning
steps, detector run caps) are checked by the loader, which `seapot validate` and `seapot run`
share, so a file `validate` passes is one `run --quick` can finish in bounded time and memory.
`terminal_safe` makes user strings (titles, names) harmless on a terminal, and `one_line`
makes any message one line of bounded length. docs/security.md lists them all.
"""

from __future__ import annotations

import os
import stat
import unicodedata

# -- files ------------------------------------------------------------------------------------
SCENARIO_MAX_BYTES = 1_000_000  # a scenario is written by hand; anything larger is not one

# -- what one quick run (`seapot run --quick`) may cost -----------------------------------------
QUICK_MAX_EPISODES = 500  # runs x episodes, summed over every method run
QUICK_MAX_STEPS = 1_000_000  # runs x episodes x the episode's step limit, summed over methods
QUICK_LEARN_EPISODES = 200  # R-MAX source episodes with --quick ([run.quick] learn_episodes)
QUICK_MAX_LEARN_STEPS = 1_000_000  # quick source episodes x the episode's step limit
QUICK_MAX_BYTES = 3_000_000_000  # estimated memory of a quick run, tables and detectors
MAX_PLANNING_STEPS = 10_000  # dyna-q simulated updates per real step (the textbook's largest is 50)
MAX_PLANNING_UPDATES = 500_000_000  # planning_steps x quick steps (about 27 s at 54 ns an update, measured)
MAX_RUN_CAP = 4096  # detector run-length bins (default 16); memory is 32 x run_cap bytes a state
DETECTOR_MAX_BYTES = 1_000_000_000  # 32 x run_cap x states, every state seen
MAX_LIBRARY_SIZE = 32  # BPR's source worlds, each solved exactly (the default is 4)
# Memory of a quick run per state of the task: the true model (5 actions x 3 successors), the
# source knowledge and the target model built from it, values and queues. Measured with
# /usr/bin/time on 65,536 and 524,288-state plan worlds: 3.8 and 2.6 kB a state.
BYTES_PER_STATE = 3_500
BYTES_PER_LIBRARY_STATE = 600  # BPR: each library world's solved Q (5 actions) and its table

# -- event log --------------------------------------------------------------------------------
EVENTS_MAX_MB = 50.0  # default [run] events_max_mb
EVENTS_MB_LIMIT = 100_000.0  # the largest cap a file may set

# -- messages ---------------------------------------------------------------------------------
MESSAGE_MAX_CHARS = 600  # an error line is cut here

_BIDI = {0x061C, 0x200E, 0x200F, *range(0x202A, 0x202F), *range(0x2066, 0x206A)}


class NotRegularFile(OSError):
    """`read_regular` refused a path; `problem` says why in words (no file name)."""

    def __init__(self, problem: str) -> None:
        super().__init__(problem)
        self.problem = problem


def read_regular(path: str | os.PathLike, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `limit` bytes.

    The file is opened without blocking (a FIFO with no writer opens at once) and `fstat`
    on the open descriptor decides: a FIFO, socket, device or directory is refused without
    reading a byte, and so is a regular file larger than `limit`; at most limit + 1 bytes are
    read, in case the file grows while it is read.

    Raises:
        NotRegularFile: missing, not a regular file, too large or unreadable (`problem` says which).
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(os.fspath(path), flags)
    except FileNotFoundError:
        raise NotRegularFile("no such file") from None
    except IsADirectoryError:
        raise NotRegularFile(f"is a directory; give a {what}") from None
    except (OSError, ValueError) as exc:  # permissions, a name the system cannot hold, NUL bytes
        raise NotRegularFile(f"cannot be opened ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise NotRegularFile(f"is a directory; give a {what}")
        if not stat.S_ISREG(st.st_mode):
            raise NotRegularFile(f"is a {_kind(st.st_mode)}, not a regular file; give a {what}")
        if st.st_size > limit:
            raise NotRegularFile(f"is {st.st_size:,} bytes; a {what} is at most {limit:,}")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise NotRegularFile(f"grew past {limit:,} bytes while read; a {what} is at most {limit:,}")
        return b"".join(chunks)
    except OSError as exc:
        if isinstance(exc, NotRegularFile):
            raise
        raise NotRegularFile(f"cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISSOCK(mode):
        return "socket"
    return "special file"


def terminal_safe(text: object, keep_newlines: bool = False) -> str:
    """`text` with control characters shown as escapes (\\x1b, \\u202e) instead of sent raw.

    C0 and C1 control characters, DEL and the bidirectional overrides are replaced, so a
    title cannot move the cursor, recolour or retitle the terminal, or reorder what follows.
    With `keep_newlines`, newlines stay (a multi-line summary)."""
    text = str(text)
    out = []
    for ch in text:
        code = ord(ch)
        if ch == "\n" and keep_newlines:
            out.append(ch)
        elif ch == "\t":
            out.append(" ")
        elif unicodedata.category(ch) == "Cc" or code in _BIDI:
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
        else:
            out.append(ch)
    return "".join(out)


def one_line(text: object, limit: int = MESSAGE_MAX_CHARS) -> str:
    """A message as one terminal-safe line of at most `limit` characters (newlines become " | ")."""
    lines = [part.strip() for part in str(text).replace("\r\n", "\n").split("\n")]
    flat = terminal_safe(" | ".join(part for part in lines if part))
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."
