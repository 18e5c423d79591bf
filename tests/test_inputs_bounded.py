"""Every input is bounded before it is read (issue 21): one test per case of the audit.

Scenario files, the Malmo missions they name and source-knowledge .npz files are read only
if they are regular files within their size limits, checked before a byte is read; settings
that `seapot run --quick` could not finish in bounded time and memory are refused by the
loader that `validate` and `run` share; every error is one line of bounded length, exit 2.
The cases that hang or exhaust memory on unbounded code run the CLI in a child process with a
timeout and a memory limit, so they fail (instead of hanging the suite) where the bound is gone.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
FIG1 = SCENARIOS / "01_figure1_obstacle_added.toml"
MEMORY = 3_000_000_000  # bytes of address space a child CLI may map (validate peaks near 0.5 GB)


def cli(*args: str, timeout: float = 60, memory: int | None = MEMORY, cwd: Path | None = None
        ) -> subprocess.CompletedProcess:
    """`python -m seapot.cli ARGS` in a child with a timeout and (optionally) an address-space cap.

    A child that outlives `timeout` is killed and reported as exit status -9 with "TIMEOUT"."""
    def limit() -> None:
        if memory is not None:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "seapot.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=cwd or ROOT,
                            preexec_fn=limit)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return subprocess.CompletedProcess(proc.args, -9, out, err + "\nTIMEOUT")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def one_error_line(result: subprocess.CompletedProcess, *fragments: str) -> str:
    """The child failed with exit status 2 and one bounded line on stderr holding `fragments`."""
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr[-2000:]
    assert len(lines[0]) <= 600 and "Traceback" not in lines[0]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


# -- scenario files: regular files only, size first ---------------------------------------------

def test_validate_refuses_a_fifo_at_once(tmp_path):
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    result = cli("validate", str(fifo), timeout=20, memory=None)
    one_error_line(result, "f.toml", "FIFO", "not a regular file")


def test_validate_refuses_a_device_without_reading_it():
    result = cli("validate", "/dev/zero", timeout=20)
    one_error_line(result, "/dev/zero", "character device")


def test_validate_refuses_a_directory(tmp_path):
    one_error_line(cli("validate", str(tmp_path), timeout=20, memory=None), "is a directory")


def test_a_huge_file_is_refused_by_its_size_before_it_is_read(tmp_path):
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(3 * 2**30)  # 3 GiB, sparse: costs nothing on disk
    result = cli("validate", str(big), timeout=30, memory=1_500_000_000)
    one_error_line(result, "3,221,225,472 bytes", "at most 1,000,000")


def test_read_regular_reads_at_most_limit_plus_one_bytes(tmp_path, monkeypatch):
    from seapot.scenario import limits

    path = tmp_path / "s.toml"
    path.write_bytes(b"x" * 10)
    got = []

    def read(fd, n, real=os.read):
        got.append(real(fd, n))
        return got[-1]

    monkeypatch.setattr(limits.os, "read", read)
    assert limits.read_regular(path, 10) == b"x" * 10
    path.write_bytes(b"x" * 10)
    got.clear()
    with pytest.raises(limits.NotRegularFile, match="at most 9"):
        limits.read_regular(path, 9)  # refused by fstat: nothing read
    assert got == []


# -- Malmo missions: regular files within 2 MB, no DTD, numbers bounded by their length -----------

def _mission(draw: str = '<DrawBlock x="0" y="3" z="1" type="planks"/>', placement: str = 'x="0.5" y="4" z="0.5"',
             prolog: str = "") -> str:
    return f"""<?xml version="1.0" encoding="UTF-8" ?>{prolog}
<Mission xmlns="http://ProjectMalmo.microsoft.com">
  <ServerSection><ServerHandlers><FlatWorldGenerator/>
    <DrawingDecorator>{draw}</DrawingDecorator>
  </ServerHandlers></ServerSection>
  <AgentSection mode="Survival"><Name>A</Name>
    <AgentStart><Placement {placement}/></AgentStart>
    <AgentHandlers><DiscreteMovementCommands/></AgentHandlers>
  </AgentSection>
</Mission>
"""


def _malmo_error(path) -> str:
    from voxelhome.errors import MalmoError
    from voxelhome.malmo import load_mission

    with pytest.raises(MalmoError) as info:
        load_mission(path)
    message = str(info.value)
    assert "\n" not in message and len(message) <= 600
    return message


def test_malmo_a_coordinate_of_100000_digits_is_refused_by_its_length(tmp_path):
    xml = tmp_path / "digits.xml"
    xml.write_text(_mission(f'<DrawBlock x="{"7" * 100_000}" y="3" z="1" type="planks"/>'))
    message = _malmo_error(xml)  # was: ValueError (Python's int digit limit) and a traceback
    assert "100,000 characters" in message and "at most 12" in message and len(message) < 300


def test_malmo_a_long_decimal_is_refused_by_its_length(tmp_path):
    xml = tmp_path / "decimal.xml"
    xml.write_text(_mission(placement=f'x="0.{"5" * 5000}" y="4" z="0.5"'))
    assert "5,002 characters" in _malmo_error(xml)


def test_malmo_an_attlist_default_cannot_turn_the_floor_into_lava(tmp_path):
    attack = '\n<!DOCTYPE Mission [<!ATTLIST DrawCuboid type CDATA "lava">]>'
    xml = tmp_path / "attlist.xml"
    xml.write_text(_mission('<DrawBlock x="0" y="3" z="1" type="planks"/>'
                            '<DrawCuboid x1="-3" y1="3" z1="-3" x2="3" y2="3" z2="3"/>', prolog=attack))
    assert "document type declaration" in _malmo_error(xml)  # was: imported, with a lava floor


def test_malmo_an_internal_entity_is_refused(tmp_path):
    xml = tmp_path / "entity.xml"
    xml.write_text(_mission('<DrawBlock x="0" y="3" z="1" type="&t;"/>',
                            prolog='\n<!DOCTYPE Mission [<!ENTITY t "planks">]>'))
    assert "document type declaration" in _malmo_error(xml)


def test_malmo_a_fifo_or_device_is_refused_at_once(tmp_path):
    fifo = tmp_path / "pipe.xml"
    os.mkfifo(fifo)
    assert "FIFO" in _malmo_error(fifo)
    assert "device" in _malmo_error("/dev/zero")
    assert "directory" in _malmo_error(tmp_path)


def test_malmo_a_large_mission_is_refused_by_its_size(tmp_path):
    from voxelhome.malmo import MAX_MISSION_BYTES

    xml = tmp_path / "padded.xml"
    text = _mission()
    xml.write_text(text.replace("</Mission>", " " * MAX_MISSION_BYTES + "</Mission>"))
    assert f"at most {MAX_MISSION_BYTES:,}" in _malmo_error(xml)  # was: read and imported


def test_scenario_with_a_malmo_fifo_names_it_and_does_not_hang(tmp_path):
    os.mkfifo(tmp_path / "m.xml")
    (tmp_path / "s.toml").write_text('[world]\nmalmo = "m.xml"\n[task]\ngoal = "start"\n')
    one_error_line(cli("validate", str(tmp_path / "s.toml"), timeout=20, memory=None), "world.malmo", "FIFO")
