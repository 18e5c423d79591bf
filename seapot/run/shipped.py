"""Source knowledge that comes with the install, for the viewer's default house.

The viewer's first launch on a fresh install computes the household's exact source knowledge,
which is 3 s of value iteration while numba's kernels are still being compiled (they run as
Python meanwhile, `web.precompile`). The same knowledge is in `seapot/knowledge/` as the file
`SourceKnowledge.save` writes, named by what makes it (the world, the task, the options, the
seed: `seapot.run.cache` keys it so, without the code version). `seapot.run.cache` takes it
instead of building it; tests/test_shipped_knowledge.py rebuilds every shipped file and fails
when the code would now make other knowledge (then `python -m seapot.run.shipped` writes them
again).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

FOLDER = Path(__file__).resolve().parents[1] / "knowledge"
ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("scenarios/houses/household.toml",)  # `seapot serve`'s default house (from a checkout)


def shipped_key(parts: Any) -> str:
    return "source-" + hashlib.sha1(json.dumps(parts, sort_keys=True, default=list).encode()).hexdigest()[:16]


def shipped_path(parts: Any) -> Path:
    return FOLDER / f"{shipped_key(parts)}.npz"


def load_shipped(parts: Any):
    """The shipped knowledge made by `parts`, or None."""
    from seapot.source import SourceKnowledge

    path = shipped_path(parts)
    if not path.is_file():
        return None
    try:
        return SourceKnowledge.load(path)
    except Exception:  # a damaged install: build it instead
        return None


def write_all() -> list[Path]:
    """Build and write the knowledge of every `SHIPPED` house's default scenario."""
    from seapot.run.knowledge import build_source_knowledge, source_parts
    from seapot.scenario import load_scenario

    FOLDER.mkdir(exist_ok=True)
    written = []
    for name in SHIPPED:
        scenario = load_scenario(ROOT / name)
        path = shipped_path(source_parts(scenario))
        build_source_knowledge(scenario).save(path)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in write_all():
        print(f"wrote {p} ({p.stat().st_size} bytes)")
    sys.exit(0)
