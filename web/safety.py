"""Small defences the viewer uses wherever a client or a file can reach it.

- `md_escape`: text for viser's Markdown, which renders raw HTML (a `<script>` in an iframe's
  `srcdoc` runs in every open page), so every string that a person, a client or a file chose
  goes through it before it is put into Markdown: the event log, scenario titles, method
  names, file names, error messages.
- `TokenBucket` and `RateLimiter`: a token bucket per client id, so one tab (or a script
  speaking the websocket protocol) cannot flood the server with edits; what exceeds the rate
  is dropped, with at most one notice per interval.
- `finite_number`: a number a client sent, or None when it is not a finite real number.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass

# Entities for what HTML gives meaning to; a backslash for what Markdown does (CommonMark lets
# any ASCII punctuation be escaped so; only these can start a construct inside a line).
_HTML = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}
_MARKDOWN = set("\\`*_[]|~#!$")
# At the start of a line: "1. " or "1) " (an ordered list), "- ", "+ " (a list), "---", "===" (a rule, a heading).
_LINE_START = re.compile(r"^(\d{1,9})([.)])(?=\s|$)|^([-+=])(?=\s|[-+=\s]*$)")


def md_escape(text: object, limit: int = 500) -> str:
    """`text` as Markdown that shows exactly those characters and makes no HTML.

    Newlines and other control characters become spaces (a newline would end a table row or
    start a heading); text longer than `limit` characters is cut with an ellipsis.
    """
    s = str(text)
    if len(s) > limit:
        s = s[: limit - 1] + "…"
    out = []
    for ch in s:
        if ch in _HTML:
            out.append(_HTML[ch])
        elif ch in _MARKDOWN:
            out.append("\\" + ch)
        elif ch < " " or ch == "\x7f":
            out.append(" ")
        else:
            out.append(ch)
    escaped = "".join(out)
    # A list item or a setext heading can only start a line; the text may be put at one.
    return _LINE_START.sub(lambda m: f"{m[1]}\\{m[2]}" if m[1] else f"\\{m[3]}", escaped, count=1)


def finite_number(value: object) -> float | None:
    """`value` as a float when it is a finite real number (not a bool), else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        f = float(value)
    except (OverflowError, ValueError):  # an int too large for a float
        return None
    return f if math.isfinite(f) else None


class TokenBucket:
    """`rate` tokens a second, at most `burst` saved up; an action costs one token.

    Args:
        rate: tokens added per second.
        burst: the bucket's size (and how full it starts).
        clock: seconds, monotonic (tests pass a fake one).
    """

    def __init__(self, rate: float, burst: float, clock: Callable[[], float] = time.monotonic) -> None:
        if not (rate > 0 and burst >= 1):
            raise ValueError(f"a token bucket needs rate > 0 and burst >= 1, not {rate}, {burst}")
        self.rate, self.burst, self.clock = float(rate), float(burst), clock
        self.tokens = float(burst)
        self.last = clock()

    def take(self, cost: float = 1.0) -> bool:
        """Spend `cost` tokens if there are that many; False (and nothing spent) if not."""
        now = self.clock()
        self.tokens = min(self.burst, self.tokens + max(0.0, now - self.last) * self.rate)
        self.last = now
        if self.tokens >= cost:
            self.tokens -= cost
            return True
        return False


@dataclass
class _Client:
    bucket: TokenBucket
    dropped: int = 0  # since the last notice
    noticed: float = -math.inf


class RateLimiter:
    """A token bucket per client id, and at most one notice per `notice_interval` per client.

    `allow(client)` says whether this client may act now. When it may not, the action is
    dropped and counted; `notice(client)` then returns how many were dropped since the last
    notice, once per interval (None otherwise), so the caller can say so without flooding.
    """

    def __init__(self, rate: float, burst: float, notice_interval: float = 3.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        TokenBucket(rate, burst, clock)  # checks the numbers
        self.rate, self.burst, self.notice_interval, self.clock = rate, burst, notice_interval, clock
        self._clients: dict[Hashable, _Client] = {}
        self._lock = threading.Lock()

    def allow(self, client: Hashable, cost: float = 1.0) -> bool:
        with self._lock:
            c = self._clients.get(client)
            if c is None:
                c = self._clients[client] = _Client(TokenBucket(self.rate, self.burst, self.clock))
            if c.bucket.take(cost):
                return True
            c.dropped += 1
            return False

    def drop(self, client: Hashable) -> None:
        """Count an action of `client` dropped for another reason (a server-wide limit)."""
        with self._lock:
            c = self._clients.get(client)
            if c is not None:
                c.dropped += 1

    def notice(self, client: Hashable) -> int | None:
        """How many of `client`'s actions were dropped since the last notice, if a notice is due."""
        with self._lock:
            c = self._clients.get(client)
            if c is None or not c.dropped:
                return None
            now = self.clock()
            if now - c.noticed < self.notice_interval:
                return None
            c.noticed, n, c.dropped = now, c.dropped, 0
            return n

    def due(self) -> list[tuple[Hashable, int]]:
        """(client, dropped) for every client whose notice is due (as `notice` gives them)."""
        with self._lock:
            clients = [c for c, state in self._clients.items() if state.dropped]
        return [(c, n) for c in clients if (n := self.notice(c))]

    def forget(self, client: Hashable) -> None:
        """A client that left: its bucket goes too."""
        with self._lock:
            self._clients.pop(client, None)
