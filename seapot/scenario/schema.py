"""Reading one table of a scenario file with key-path-aware checks and messages.

Every value of a scenario file is read through a `Section`, which knows the file and the key
path (`task.goal`, `events[2].add`), so that every problem is reported as
`FILE: KEY: what is wrong; what is accepted` without the loader repeating itself. Values are
what `tomllib` returns: str, int, float, bool, list, dict and date/time objects.
"""

from __future__ import annotations

import datetime as _dt
import difflib
import json
import math
from typing import Any, Iterable

from seapot.exceptions import ConfigError
from voxelhome.world import Heading

MISSING: Any = object()



class ScenarioError(ConfigError):
    """A scenario file that cannot be used.

    Attributes:
        path: the file (or "<string>", "--set").
        key: the key path inside it ("task.goal", "events[0].add"), or "" for the whole file.
        problem: the message without the file and key.
    """

    def __init__(self, path: str, key: str, problem: str) -> None:
        self.path, self.key, self.problem = str(path), key, problem
        where = f"{self.path}: {key}: " if key else f"{self.path}: "
        super().__init__(where + problem)


def show(value: Any, limit: int = 60) -> str:
    """A value as it would be written in TOML, shortened for messages."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value, ensure_ascii=False)
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k} = {show(v, 20)}" for k, v in list(value.items())[:4]) + (
            ", ..." if len(value) > 4 else "") + "}"
    elif isinstance(value, list):
        text = "[" + ", ".join(show(v, 20) for v in value[:6]) + (", ..." if len(value) > 6 else "") + "]"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def kind_of(value: Any) -> str:
    """The TOML type name of a value, for "expected X, got Y" messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (_dt.date, _dt.time, _dt.datetime)):
        return "a date/time"
    return type(value).__name__


def got(value: Any) -> str:
    return f"got {show(value)} ({kind_of(value)})"


def closest(name: str, choices: Iterable[str]) -> str:
    """' (did you mean X?)' for the closest choice, or ''."""
    match = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


def is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: Any) -> bool:
    return (is_int(value) or isinstance(value, float)) and not isinstance(value, bool)


class Section:
    """One table of a scenario file, read key by key.

    Args:
        data: the table (anything: a non-table is reported).
        key: its key path ("" for the top level).
        path: the file, for messages.
    """

    def __init__(self, data: Any, key: str, path: str) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(path, key, f"expected a table, {got(data)}")
        self.data, self.key, self.path = data, key, path

    def sub(self, name: str | int) -> str:
        """The key path of a child: `task.goal`, `events[2]`."""
        if isinstance(name, int):
            return f"{self.key}[{name}]"
        return f"{self.key}.{name}" if self.key else name

    def error(self, name: str | int | None, problem: str) -> ScenarioError:
        return ScenarioError(self.path, self.sub(name) if name is not None else self.key, problem)

    def allow(self, allowed: Iterable[str], what: str = "key") -> None:
        """Reject keys not in `allowed`, naming the closest allowed one and listing them all."""
        allowed = list(allowed)
        for name in self.data:
            if name not in allowed:
                listing = ", ".join(allowed) if allowed else "none"
                raise self.error(name, f"unknown {what}{closest(name, allowed)}; allowed here: {listing}")

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = MISSING) -> Any:
        if name in self.data:
            return self.data[name]
        if default is MISSING:
            raise self.error(name, "missing; this key is required")
        return default

    def integer(self, name: str, default: Any = MISSING, lo: int | None = None, hi: int | None = None) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        return check_int(value, self.path, self.sub(name), lo, hi)

    def number(self, name: str, default: Any = MISSING, lo: float | None = None, hi: float | None = None) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        if not is_number(value) or not math.isfinite(value):
            raise self.error(name, f"expected a number, {got(value)}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(name, f"must be {_range(lo, hi)}, got {show(value)}")
        return float(value)

    def string(self, name: str, default: Any = MISSING, choices: Iterable[str] | None = None) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        if not isinstance(value, str):
            accepted = f"one of {', '.join(map(repr, choices))}" if choices is not None else "a string"
            raise self.error(name, f"expected {accepted}, {got(value)}")
        if choices is not None:
            choices = list(choices)
            if value not in choices:
                raise self.error(name, f"unknown value {value!r}{closest(value, choices)}; "
                                       f"accepted: {', '.join(choices)}")
        return value

    def boolean(self, name: str, default: Any = MISSING) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, {got(value)}")
        return value

    def array(self, name: str, default: Any = MISSING) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        if not isinstance(value, list):
            raise self.error(name, f"expected an array, {got(value)}")
        return value

    def table(self, name: str, default: Any = MISSING) -> Any:
        value = self.raw(name, default)
        if value is default and name not in self.data:
            return value
        return Section(value, self.sub(name), self.path)

    def strings(self, name: str, default: Any = MISSING) -> Any:
        """An array of strings."""
        value = self.array(name, default)
        if value is default and name not in self.data:
            return value
        for i, item in enumerate(value):
            if not isinstance(item, str):
                raise ScenarioError(self.path, f"{self.sub(name)}[{i}]", f"expected a string, {got(item)}")
        return list(value)


def check_int(value: Any, path: str, key: str, lo: int | None = None, hi: int | None = None) -> int:
    if not is_int(value):
        hint = " (write it without a decimal point)" if isinstance(value, float) and value.is_integer() else ""
        raise ScenarioError(path, key, f"expected a whole number{hint}, {got(value)}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ScenarioError(path, key, f"must be {_range(lo, hi)}, got {value}")
    return int(value)


def _range(lo: float | None, hi: float | None) -> str:
    if lo is not None and hi is not None:
        return f"between {lo} and {hi}"
    return f"at least {lo}" if lo is not None else f"at most {hi}"


def heading_of(value: Any, path: str, key: str) -> int:
    """A heading from 0..3 or a name (north, east, south, west)."""
    if isinstance(value, str) and value.upper() in Heading.__members__:
        return int(Heading.parse(value))
    if is_int(value) and 0 <= value < 4:
        return int(value)
    raise ScenarioError(path, key, f"expected a heading (north, east, south, west or 0..3), {got(value)}")
