"""Number and type attributes of a mission, checked before `int()` or `float()` sees them.

Why a module: an attribute is refused by its length first (a 10 MB digit string costs nothing),
then by its xs:int / xs:decimal syntax (no exponent, NaN or infinity), then by Minecraft's
world border; every coordinate, radius and reward of the importer goes through here.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

from voxelhome.errors import MalmoError


WORLD_LIMIT = 30_000_000  # Minecraft's world border is at +-29,999,984; coordinates beyond are refused
MAX_INT_CHARS = 12  # an xs:int attribute (Minecraft's world is 9 digits wide) is refused beyond this
MAX_DECIMAL_CHARS = 24  # an xs:decimal attribute, sign, point and fraction included
_XS_INT = re.compile(r"\s*[+-]?[0-9]+\s*")
_XS_DECIMAL = re.compile(r"\s*[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)\s*")


def _attribute(el: ET.Element | dict, name: str, where: str, required: bool, max_chars: int,
               noun: str) -> str | None:
    """The raw text of attribute `name` (None if absent and not `required`), refused by its
    length before any conversion: a 100,000-digit number would hit Python's digit limit."""
    raw = el.get(name)
    if raw is None:
        if required:
            raise MalmoError(f"{where} has no {name!r} attribute")
        return None
    if len(raw.strip()) > max_chars:
        raise MalmoError(f"{where}: {name}={raw.strip()[:16]!r}... has {len(raw.strip()):,} characters; {noun} "
                         f"here has at most {max_chars} (and lies inside Minecraft's world)")
    return raw


def _number(el: ET.Element | dict, name: str, where: str, default: float | None = None,
            limit: float = WORLD_LIMIT) -> float:
    """An xs:decimal attribute: digits and a point only (no exponent, NaN or infinity), |value| <= limit."""
    raw = _attribute(el, name, where, default is None, MAX_DECIMAL_CHARS, "a number")
    if raw is None:
        return default
    if not _XS_DECIMAL.fullmatch(raw):
        raise MalmoError(f"{where}: {name}={raw!r} is not a number (xs:decimal: digits and a point)")
    value = float(raw)
    if not math.isfinite(value) or abs(value) > limit:
        if limit == WORLD_LIMIT:
            raise MalmoError(f"{where}: {name}={raw!r} is outside Minecraft's world (at most {WORLD_LIMIT:,})")
        raise MalmoError(f"{where}: {name}={raw!r} is too large (at most {limit:g})")
    return value


def _int(el: ET.Element, name: str, where: str, default: int | None = None) -> int:
    """An xs:int attribute, also bounded by Minecraft's world border (WORLD_LIMIT)."""
    raw = _attribute(el, name, where, default is None, MAX_INT_CHARS, "an integer")
    if raw is None:
        return default
    if not _XS_INT.fullmatch(raw):
        raise MalmoError(f"{where}: {name}={raw!r} is not an integer (xs:int: digits only)")
    value = int(raw)
    if abs(value) > WORLD_LIMIT:
        raise MalmoError(f"{where}: {name}={raw!r} is outside Minecraft's world (at most {WORLD_LIMIT:,})")
    return value


def _type(el: ET.Element, where: str, attr: str = "type") -> str:
    value = (el.get(attr) or "").strip()
    if not value:
        raise MalmoError(f"{where} has no {attr!r} attribute")
    return value.removeprefix("minecraft:")


def _types(el: ET.Element, where: str) -> list[str]:
    """A BlockList attribute: block types separated by spaces."""
    return [t.removeprefix("minecraft:") for t in _type(el, where).split()]


def _xyz(el: ET.Element, where: str, suffix: str = "") -> tuple[int, int, int]:
    return tuple(_int(el, a + suffix, where) for a in "xyz")
