"""A small TOML writer for the scenarios the viewer saves (`web.keep`): tables, arrays of tables,
strings, numbers, booleans and arrays of them, which is all a scenario file holds.

The standard library reads TOML (`tomllib`) but does not write it, and no writer is a
dependency of seapot; what `tomllib` reads back from this writer's output is what was given
(tests/test_viewer_keep.py checks it).
"""

from __future__ import annotations

import json
import math
import re

BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def dumps(tables: dict) -> str:
    """`tables` as TOML text: plain values first, then tables, then arrays of tables."""
    lines: list[str] = []
    _table(tables, (), lines)
    return "\n".join(lines).strip() + "\n"


def _key(key) -> str:
    key = str(key)
    return key if BARE_KEY.match(key) else json.dumps(key)


def _is_table_array(value) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _table(table: dict, path: tuple[str, ...], lines: list[str]) -> None:
    plain = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in plain.items():
        lines.append(f"{_key(k)} = {value(v)}")
    for k, v in table.items():
        if isinstance(v, dict):
            lines += ["", "[" + ".".join(_key(p) for p in (*path, k)) + "]"]
            _table(v, (*path, k), lines)
    for k, v in table.items():
        if _is_table_array(v):
            for item in v:
                lines += ["", "[[" + ".".join(_key(p) for p in (*path, k)) + "]]"]
                _table(item, (*path, k), lines)


def value(v) -> str:
    """One TOML value (inline tables for tables inside arrays)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(int(v))
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v).replace("\x7f", "\\u007f")  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {value(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "item"):  # a numpy number
        return value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} as TOML")
