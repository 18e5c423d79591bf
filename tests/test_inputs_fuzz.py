"""Fuzzing the input bounds (issue 21), kept small: well under a minute in all.

- Scenario files (mutations of scenarios/*.toml, sizes pushed to and past their limits): a file
  `validate` passes finishes `run --quick` within a time and memory budget (in a forked child
  with an address-space cap and a timeout), and every refusal is one line of bounded length
  with exit status 2.
- Malmo missions (mutations of tests/data/malmo and scenarios/malmo): `load_mission` imports
  the file or raises the one-line MalmoError, never another exception.
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import io
import json
import multiprocessing
import os
import resource
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from seapot.cli import main
from seapot.scenario import load_scenario
from seapot.scenario import limits as L

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
FILES = sorted(SCENARIOS.glob("*.toml"))
BASES = [(p, tomllib.loads(p.read_text())) for p in FILES]
MISSIONS = sorted((ROOT / "tests" / "data" / "malmo").glob("*.xml")) + sorted((SCENARIOS / "malmo").glob("*.xml"))
RUN_SECONDS = 60  # a quick run the validator passed finishes within this (they take 0.3-3 s here)
RUN_BYTES = L.QUICK_MAX_BYTES + 500_000_000  # ... and within the memory estimate's bound, plus slack

# Where a run's cost comes from: each key path, and values at, around and far past its limit
# (mostly modest, so that many files pass and are run).
SIZES = st.one_of(st.integers(1, 30), st.integers(1, 30), st.integers(1, 30),
                  st.sampled_from([0, 50, 100, 200, 499, 500, 501, 1000, 4096, 4097, 10_000, 10_001, 100_000,
                                   10**6, 10**8, 2 * 10**9, 2**31 - 1, 2**40]),
                  st.integers(-5, 2**40))
COMMON = [("run", "quick", "runs"), ("run", "quick", "episodes"), ("run", "quick", "compare_episodes"),
          ("run", "runs"), ("run", "episodes"), ("task", "max_steps"), ("source", "learn_episodes"),
          ("run", "quick", "learn_episodes"), ("run", "events_max_mb")]
BY_METHOD = {"dyna-q": [("agent", "planning_steps")], "bpr": [("agent", "library_size")],
             "seapot": [("agent", "n"), ("agent", "n_max"), ("agent", "detector", "run_cap"),
                        ("agent", "detector", "window"), ("agent", "actions")]}
METHODS = ["seapot", "dyna-q", "rmax", "bpr", "ppr", "seapot-paper", "no_subspace", "source"]


def _set(data: dict, path: tuple, value) -> None:
    node = data
    for key in path[:-1]:
        if not isinstance(node.get(key), dict):
            node[key] = {}
        node = node[key]
    node[path[-1]] = value


@st.composite
def costly(draw):
    """A scenario of scenarios/ with a few of its cost settings changed."""
    path, data = draw(st.sampled_from(BASES))
    data = copy.deepcopy(data)
    method = data.get("agent", {}).get("method", "seapot")
    if draw(st.integers(0, 2)) == 0:
        method = draw(st.sampled_from(METHODS))
        data["agent"] = {"method": method}
    keys = COMMON + BY_METHOD.get(method.removesuffix("-paper"), []) + (
        [("world", "margin")] if "malmo" in data.get("world", {}) else [])
    for key in draw(st.lists(st.sampled_from(keys), min_size=1, max_size=3, unique=True)):
        if key == ("agent", "actions"):
            _set(data, key, draw(st.lists(st.integers(-2, 9), min_size=1, max_size=4)))
        else:
            _set(data, key, draw(SIZES))
    if draw(st.booleans()) and "start" in data.get("task", {}) and data["task"]["start"] != "mission":
        data["task"]["start"] = "random"
    return path, data


def _toml(value, top: bool = True) -> str:
    """TOML text of a parsed scenario: top-level keys, every table inline."""
    if top:
        return "\n".join(f"{json.dumps(k)} = {_toml(v, False)}" for k, v in value.items()) + "\n"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if value != value else ("inf" if value == float("inf") else "-inf" if value < -1e308 else repr(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v, False) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v, False)}" for k, v in value.items()) + "}"


def _validate(path: Path) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["validate", str(path)])
    return rc, err.getvalue()


def _child(path: str, out: str, conn) -> None:
    """Run the quick run in a forked child under an address-space cap; report seconds or the error."""
    with open("/proc/self/status") as f:
        vm = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (vm + RUN_BYTES, vm + RUN_BYTES))
    try:
        from seapot.run.headless import run_scenario

        t0 = time.perf_counter()
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            run_scenario(load_scenario(path), quick=True, out_dir=out)
        conn.send(("ok", time.perf_counter() - t0))
    except BaseException as exc:  # noqa: BLE001 -- whatever it is, the parent reports it
        conn.send(("error", f"{type(exc).__name__}: {str(exc)[:500]}"))
    finally:
        conn.close()
        os._exit(0)


def _quick_run(path: Path) -> tuple[str, object]:
    ctx = multiprocessing.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(str(path), str(path.parent / "out"), child))
    proc.start()
    child.close()
    try:
        if parent.poll(RUN_SECONDS):
            return parent.recv()
        return "timeout", RUN_SECONDS
    finally:
        if proc.is_alive():
            proc.kill()  # the child this test started, by its own handle
        proc.join(5)


FUZZ = settings(max_examples=int(os.environ.get("INPUTS_FUZZ_EXAMPLES", 40)), deadline=datetime.timedelta(seconds=150),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], derandomize=True)


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Compile the numba kernels once in this process, so forked children do not each compile them."""
    from seapot.run.headless import run_scenario

    run_scenario(load_scenario(FILES[0]), quick=True)


@FUZZ
@given(costly())
def test_validate_ok_means_run_quick_finishes_within_budget(case):
    origin, data = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / origin.name
        if "world" in data and "malmo" in data["world"]:  # relative to the scenario file
            data["world"]["malmo"] = str(origin.parent / data["world"]["malmo"])
        path.write_text(_toml(data))
        rc, err = _validate(path)
        if rc != 0:
            lines = err.strip().splitlines()
            assert rc == 2 and len(lines) == 1 and len(lines[0]) <= L.MESSAGE_MAX_CHARS, err
            event(f"refused: {lines[0].split(': ')[2] if lines[0].count(': ') >= 2 else lines[0][:40]}")
            return
        event("validated; run --quick")
        status, value = _quick_run(path)
        assert status == "ok", (status, value, _toml(data)[-600:])
        assert value < RUN_SECONDS


@st.composite
def mutated_text(draw):
    """A scenario file's text with a few bytes or lines changed: syntax errors included."""
    text = draw(st.sampled_from(FILES)).read_text()
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, max(len(lines) - 1, 0)))
        op = draw(st.sampled_from(["delete", "dup", "garble", "insert"]))
        if op == "delete" and lines:
            del lines[i]
        elif op == "dup" and lines:
            lines.insert(i, lines[i])
        elif op == "garble" and lines:
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(st.text(max_size=6)) + lines[i][j:]
        else:
            lines.insert(i, draw(st.sampled_from(['title = "\\u001b[2J"', "[run]", 'x = """', "quick = {",
                                                   "planning_steps = 99999999999", "[[events]]", "\x00", "\x1b[31m"])))
    return "\n".join(lines)


@settings(max_examples=80, deadline=datetime.timedelta(seconds=20),
          suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(mutated_text())
def test_every_validate_error_is_one_bounded_line_exit_2(text):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.toml"
        path.write_text(text, errors="surrogatepass")
        (Path(tmp) / "malmo").symlink_to(SCENARIOS / "malmo")
        rc, err = _validate(path)
    assert rc in (0, 2)
    event(f"exit {rc}")
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and len(lines[0]) <= L.MESSAGE_MAX_CHARS, err
        assert "\x1b" not in err and "Traceback" not in err


# -- Malmo missions -------------------------------------------------------------------------------

ATTRS = st.one_of(st.sampled_from(["0", "-1", "3", "55", "0.5", "1e3", "nan", "inf", "", " ", "stone", "lava",
                                   "air", "9" * 13, "9" * 100_000, "-29999999", "30000001", "2147483648",
                                   "0." + "5" * 30, "&amp;", "random", "true"]),
                  st.integers(-2**40, 2**40).map(str), st.text(max_size=12))


@st.composite
def mutated_mission(draw):
    path = draw(st.sampled_from(MISSIONS))
    root = ET.fromstring(path.read_bytes())
    elements = list(root.iter())
    for _ in range(draw(st.integers(1, 4))):
        el = draw(st.sampled_from(elements))
        op = draw(st.sampled_from(["attr", "attr", "new_attr", "drop_attr", "drop", "dup", "text"]))
        if op == "attr" and el.attrib:
            el.set(draw(st.sampled_from(sorted(el.attrib))), draw(ATTRS))
        elif op == "new_attr":
            el.set(draw(st.sampled_from(["x", "y", "z", "x1", "y2", "radius", "type", "reward", "yaw", "width",
                                         "length", "scale", "tolerance", "slot", "quantity"])), draw(ATTRS))
        elif op == "drop_attr" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif op in ("drop", "dup"):
            parent = next((p for p in root.iter() if el in list(p)), None)
            if parent is not None:
                if op == "drop":
                    parent.remove(el)
                else:
                    parent.append(copy.deepcopy(el))
        else:
            el.text = draw(ATTRS)
    data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    prefix = draw(st.sampled_from([b"", b"", b"", b'<!DOCTYPE Mission [<!ATTLIST DrawCuboid type CDATA "lava">]>\n']))
    if prefix:
        head, _, rest = data.partition(b"?>")
        data = head + b"?>\n" + prefix + rest
    if draw(st.integers(0, 9)) == 0:
        data = data[: draw(st.integers(0, len(data)))]
    return data


@settings(max_examples=80, deadline=datetime.timedelta(seconds=20),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large], derandomize=True)
@given(mutated_mission())
def test_malmo_importer_imports_or_raises_one_line(data):
    import warnings

    from voxelhome.errors import MalmoError
    from voxelhome.malmo import load_mission

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.xml"
        path.write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                load_mission(path)
                event("imported")
            except MalmoError as exc:
                message = str(exc)
                event("refused")
                assert "\n" not in message and message.startswith(str(path)), message[:300]
                assert len(message) <= 2000, message[:300]
