"""Reading a mission file: the bounded read, the DTD refusal, and finding elements by local name.

Why a module: this is the importer's only contact with untrusted bytes (docs/security.md).
Only a regular file of at most MAX_MISSION_BYTES is read, its size checked by `fstat` before a
byte is read; a document type declaration is refused, as are more than MAX_ELEMENTS elements,
all before ElementTree builds a tree.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
import xml.parsers.expat as expat
from pathlib import Path

from voxelhome.errors import MalmoError


MAX_MISSION_BYTES = 2_000_000  # Malmo's sample missions are at most 25 kB
MAX_ELEMENTS = 20_000  # XML elements of a mission (the samples have at most 433)


def _local(tag: object) -> str:
    """An element's tag without its namespace (comments and the like give '')."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _children(el: ET.Element | None, name: str) -> list[ET.Element]:
    return [] if el is None else [c for c in el if _local(c.tag) == name]


def _find(el: ET.Element | None, *names: str) -> ET.Element | None:
    """The first element down the path of local names, or None."""
    for name in names:
        found = _children(el, name)
        if not found:
            return None
        el = found[0]
    return el


def _read_root(path: str | Path) -> tuple[Path, ET.Element]:
    path = Path(path)
    data = _read_bounded(path)
    _refuse_dtd(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise MalmoError(f"{path}: not a readable XML file ({exc})") from None
    if _local(root.tag) != "Mission":
        raise MalmoError(f"{path}: the root element is <{_local(root.tag)}>, not a Malmo <Mission>")
    return path, root


def _read_bounded(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_MISSION_BYTES, its size checked before reading.

    Opened without blocking, so a FIFO is refused at once, as are devices and directories
    (by `fstat` on the open descriptor); at most MAX_MISSION_BYTES + 1 bytes are read."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise MalmoError(f"{path}: no such Malmo mission file") from None
    except (OSError, ValueError) as exc:
        raise MalmoError(f"{path}: cannot open the Malmo mission file ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode)
                    else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a special file")
            raise MalmoError(f"{path}: is {kind}, not a regular file; a Malmo mission is an XML file")
        if st.st_size > MAX_MISSION_BYTES:
            raise MalmoError(f"{path}: is {st.st_size:,} bytes; Malmo mission files are at most {MAX_MISSION_BYTES:,}")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= MAX_MISSION_BYTES:
            chunk = os.read(fd, MAX_MISSION_BYTES + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise MalmoError(f"{path}: cannot read the Malmo mission file ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if total > MAX_MISSION_BYTES:
        raise MalmoError(f"{path}: grew past {MAX_MISSION_BYTES:,} bytes while read; Malmo mission files are at most "
                         f"{MAX_MISSION_BYTES:,}")
    return b"".join(chunks)


class _Refused(Exception):
    pass


def _refuse_dtd(path: Path, data: bytes) -> None:
    """Refuse a document type declaration (so any DTD: entities, ATTLIST defaults) and more than
    MAX_ELEMENTS elements, in one pass of expat before the tree is built.

    A DTD can change what the file says without it being visible where it is used: an ATTLIST
    default turns every DrawCuboid without a type into lava, an entity expands to anything.
    Malmo's own missions have none (they are validated against Mission.xsd, not a DTD)."""
    parser = expat.ParserCreate()
    count = [0]

    def doctype(name, *_):
        raise _Refused(f"has a document type declaration (<!DOCTYPE {str(name)[:40]} ...>); Malmo missions need none "
                       "and the importer refuses DTDs, entities and attribute defaults")

    def entity(name, *_):
        raise _Refused(f"declares an entity ({str(name)[:40]!r}); the importer refuses DTDs and entities")

    def element(*_):
        count[0] += 1
        if count[0] > MAX_ELEMENTS:
            raise _Refused(f"has more than {MAX_ELEMENTS:,} XML elements; the importer reads at most that many")

    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    parser.UnparsedEntityDeclHandler = entity
    parser.StartElementHandler = element
    try:
        parser.Parse(data, True)
    except _Refused as exc:
        raise MalmoError(f"{path}: {exc}") from None
    except expat.ExpatError as exc:
        raise MalmoError(f"{path}: not a readable XML file ({exc})") from None


def _no_drawing_message(path: Path, root: ET.Element) -> str:
    others = sorted({_local(e.tag) for e in root.iter() if _local(e.tag).endswith("Decorator")})
    uses = f" (it uses {', '.join(others)}, which the importer does not read)" if others else ""
    return (
        f"{path}: no DrawingDecorator or MazeDecorator in ServerSection/ServerHandlers, so the mission "
        f"draws no arena to import{uses}; the importer needs a DrawingDecorator"
    )


def _agent_section(root: ET.Element, path: Path) -> ET.Element:
    agents = _children(root, "AgentSection")
    if not agents:
        raise MalmoError(f"{path}: no <AgentSection>; a Malmo mission needs one per agent")
    return agents[0]
