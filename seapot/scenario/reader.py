"""Reading scenario TOML into plain dicts: syntax errors with line and column, `--set` overrides.

`tomllib` (standard library) does the parsing. Its errors end in "(at line L, column C)"; they
are turned into `FILE, line L, column C: ...` with the offending line shown, so that a person
finds the typo without counting. `apply_override` edits the parsed dict with `key.path=value`
before the schema is checked, so an override is reported exactly like a value in the file.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from seapot.scenario.limits import SCENARIO_MAX_BYTES, NotRegularFile, read_regular
from seapot.scenario.schema import ScenarioError, got

_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_END = re.compile(r"\s*\(at end of document\)\s*$")
_SEGMENT = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
MAX_BYTES = SCENARIO_MAX_BYTES  # a scenario is written by hand; anything larger is not one


def read_text(path: str | Path) -> str:
    """The file's text: a regular file of at most MAX_BYTES, its size checked before reading.

    Raises:
        ScenarioError: missing, a directory, a FIFO or device, too large, or not UTF-8.
    """
    try:
        data = read_regular(path, MAX_BYTES, "scenario file (.toml)")
    except NotRegularFile as exc:
        raise ScenarioError(str(path), "", exc.problem) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(str(path), "", f"is not UTF-8 text (byte {exc.start}); TOML files are UTF-8") from None


def parse_toml(text: str, path: str) -> dict[str, Any]:
    """Parse TOML text.

    Raises:
        ScenarioError: a syntax error, naming the line and column and quoting the line.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        m = _POSITION.search(message)
        if m:
            line, col = int(m.group(1)), int(m.group(2))
            problem = message[: m.start()]
            lines = text.splitlines()
            quoted = lines[line - 1].strip() if 0 < line <= len(lines) else ""
            snippet = f" (the line reads: {quoted[:100]})" if quoted else ""
            raise ScenarioError(f"{path}, line {line}, column {col}", "",
                                f"TOML syntax error: {problem}{snippet}") from None
        problem = _END.sub("", message)
        raise ScenarioError(path, "", f"TOML syntax error at the end of the file: {problem}") from None
    except RecursionError:
        raise ScenarioError(path, "", "TOML nested too deeply to read") from None


def parse_value(text: str) -> Any:
    """An override's value: TOML syntax if it parses (4, 0.1, true, "a", [1, 2]), else a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, RecursionError):
        return text


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply `key.path=value` (e.g. `agent.n=4`, `run.episodes=10`, `events[0].step=3`) in place.

    Raises:
        ScenarioError: no '=', an empty or malformed key, or a path through a non-table.
    """
    where = f"--set {assignment}"
    if "=" not in assignment:
        raise ScenarioError(where, "", "expected KEY=VALUE, e.g. agent.n=4 or run.episodes=10")
    key, _, value_text = assignment.partition("=")
    key = key.strip()
    steps: list[str | int] = []
    for part in key.split("."):
        m = _SEGMENT.match(part.strip())
        if not m:
            raise ScenarioError(where, "", f"bad key {key!r}; keys look like agent.n, task.goal or events[0].step")
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    node: Any = data
    done = ""
    for step, nxt in zip(steps, steps[1:]):
        done = _join(done, step)
        node = _descend(node, step, nxt, where, done)
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(where, "", f"{done} has no element [{last}]")
        node[last] = parse_value(value_text.strip())
    else:
        if not isinstance(node, dict):
            raise ScenarioError(where, "", f"{done} is not a table, {got(node)}")
        node[last] = parse_value(value_text.strip())


def _join(label: str, step: str | int) -> str:
    if isinstance(step, int):
        return f"{label}[{step}]"
    return f"{label}.{step}" if label else step


def _descend(node: Any, step: str | int, nxt: str | int, where: str, done: str) -> Any:
    if isinstance(step, int):
        if not isinstance(node, list) or step >= len(node):
            raise ScenarioError(where, "", f"{done} does not exist")
        return node[step]
    if not isinstance(node, dict):
        raise ScenarioError(where, "", f"cannot set inside {done!r}: it is not a table")
    if step not in node:
        if isinstance(nxt, int):
            raise ScenarioError(where, "", f"{done} does not exist")
        node[step] = {}
    return node[step]
