"""Compare two folders of benchmarks/byte_for_byte.sh: every scenario's events.jsonl,
results.json and summary.txt byte for byte; the quick experiment's rewards.csv byte for byte,
and its JSON files ignoring what a clock or the code's fingerprint writes.

Run: python benchmarks/byte_for_byte_compare.py BEFORE AFTER   (exit status 1 if any differ)
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

CLOCK = {"seconds", "compute_seconds", "load", "fingerprint", "code"}


def _strip(o):
    if isinstance(o, dict):
        return {k: _strip(v) for k, v in o.items() if k not in CLOCK}
    if isinstance(o, list):
        return [_strip(v) for v in o]
    return o


def compare(a: Path, b: Path) -> int:
    bad = 0
    for d in sorted(p for p in (a / "scenarios").iterdir() if p.is_dir()):
        for name in ("events.jsonl", "results.json", "summary.txt"):
            x, y = d / name, b / "scenarios" / d.name / name
            same = y.exists() and x.read_bytes() == y.read_bytes()
            bad += not same
            print("same  " if same else "DIFFER", d.name, name, hashlib.sha256(x.read_bytes()).hexdigest()[:12])
    qa, qb = a / "experiment", b / "experiment"
    csv_a, csv_b = (qa / "rewards.csv").read_bytes(), (qb / "rewards.csv").read_bytes()
    bad += csv_a != csv_b
    print("same  " if csv_a == csv_b else "DIFFER", "rewards.csv", hashlib.sha256(csv_a).hexdigest())
    files = ["summary.json"] + [f"{sub}/{p.name}" for sub in ("claims", "runs") for p in sorted((qa / sub).iterdir())]
    for f in files:
        x, y = qa / f, qb / f
        if not y.exists():
            same = False
        elif f.endswith(".json"):
            same = _strip(json.loads(x.read_text())) == _strip(json.loads(y.read_text()))
        else:
            same = x.read_bytes() == y.read_bytes()
        if not same:
            bad += 1
            print("DIFFER", f)
    print(f"{len(files)} experiment files compared, ignoring {sorted(CLOCK)}")
    print("ALL SAME" if not bad else f"{bad} DIFFER")
    return bad


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    sys.exit(1 if compare(Path(sys.argv[1]), Path(sys.argv[2])) else 0)
