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


def _child(argv: list[str], timeout: float, memory: int | None, cwd: Path | None = None
           ) -> subprocess.CompletedProcess:
    """`argv` under this Python in a child with a timeout and (optionally) an address-space cap.

    A child that outlives `timeout` is killed and reported as exit status -9 with "TIMEOUT"."""
    def limit() -> None:
        if memory is not None:
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=cwd or ROOT,
                            preexec_fn=limit)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return subprocess.CompletedProcess(proc.args, -9, out, err + "\nTIMEOUT")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def cli(*args: str, timeout: float = 60, memory: int | None = MEMORY, cwd: Path | None = None
        ) -> subprocess.CompletedProcess:
    """`python -m seapot.cli ARGS` in a bounded child (`_child`)."""
    return _child(["-m", "seapot.cli", *args], timeout, memory, cwd)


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


# -- source knowledge (.npz): members checked before they are decompressed or used --------------

def py(code: str, timeout: float = 60, memory: int | None = MEMORY) -> subprocess.CompletedProcess:
    """Python `code` in a child with a timeout and an address-space cap (as `cli`)."""
    return _child(["-c", code], timeout, memory)


def _raw_zip(path: Path, members: list[tuple[str, bytes, int, int]]) -> None:
    """A zip of deflated members given as (name, raw deflate stream, declared size, crc32),
    written by hand so that a member can declare any size without being compressed here."""
    import struct

    body, directory = b"", b""
    for name, data, size, crc in members:
        offset = len(body)
        local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 8, 0, 0, crc, len(data), size, len(name), 0)
        body += local + name.encode() + data
        directory += struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 8, 0, 0, crc, len(data), size,
                                 len(name), 0, 0, 0, 0, 0, offset) + name.encode()
    end = struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(directory), len(body), 0)
    path.write_bytes(body + directory + end)


def _deflated(data: bytes) -> bytes:
    import zlib

    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    return c.compress(data) + c.flush()


def _zip_bomb(path: Path, gib: float = 4.0) -> int:
    """A source-knowledge .npz whose 'source_policy' member inflates to `gib` GiB of zeros, from a
    4 MB file: one MiB of zeros is deflated once (a full flush resets the compressor, so every
    further MiB deflates to the same bytes) and its block repeated."""
    import zlib

    import numpy as np

    chunk = 1 << 20
    n = int(gib * 1024) - 1
    header = np.lib.format.header_data_from_array_1_0(np.zeros(0, np.int64))
    header["shape"] = ((n * chunk) // 8,)
    buf = __import__("io").BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    head = buf.getvalue()
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    stream = c.compress(head) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(bytes(chunk)) + c.flush(zlib.Z_FULL_FLUSH)
    stream += block * n + c.flush()
    size = len(head) + n * chunk
    text = '{"format": "seapot.source-knowledge", "metadata": {}, "version": 2}'
    arr = np.array(text)
    hbuf = __import__("io").BytesIO()
    np.lib.format.write_array(hbuf, arr)
    hdata = hbuf.getvalue()
    _raw_zip(path, [("header.npy", _deflated(hdata), len(hdata), zlib.crc32(hdata)),
                    ("source_policy.npy", stream, min(size, 0xFFFFFFFF), 0)])
    return size


def test_a_zip_bomb_npz_is_refused_before_it_is_decompressed(tmp_path):
    bomb = tmp_path / "bomb.npz"
    size = _zip_bomb(bomb)
    assert bomb.stat().st_size < 8_000_000 and size > 4 * 10**9
    result = py("import sys\nfrom seapot.source import SourceKnowledge\nfrom seapot.exceptions import ArtifactError\n"
                f"try:\n    SourceKnowledge.load({str(bomb)!r})\nexcept ArtifactError as e:\n"
                "    print(e)\n    sys.exit(2)\n", timeout=20)
    assert result.returncode == 2, (result.returncode, result.stderr[-1500:])  # was: 76 s and 4.1 GiB
    assert "'source_policy'" in result.stdout and "declares" in result.stdout and "at most" in result.stdout


@pytest.mark.parametrize("member, shape, fragment", [
    ("q", (2**36, 2), "member 'q' declares shape (68719476736, 2) of <f8 (1,099,511,627,776 bytes), which does not"),
    ("value", (2**37,), "member 'value' has shape (137438953472,); expected (2,000)"),
])
def test_an_npz_member_whose_header_lies_about_its_size_is_refused(tmp_path, member, shape, fragment):
    import io
    import zipfile

    import numpy as np

    from seapot.exceptions import ArtifactError
    from seapot.source import SourceKnowledge

    good = _taxi_file(tmp_path)
    path = tmp_path / "liar.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(path, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == f"{member}.npy":  # a header declaring 1 TiB of float64s over a few kB
                buf = io.BytesIO()
                header = np.lib.format.header_data_from_array_1_0(np.zeros(0))
                header["shape"] = shape
                np.lib.format.write_array_header_1_0(buf, header)
                data = buf.getvalue() + data[128:]
            dst.writestr(info.filename, data)
    with pytest.raises(ArtifactError) as info:  # was: MemoryError (numpy allocates what the header says)
        SourceKnowledge.load(path)
    assert fragment in str(info.value)


_TAXI: dict = {}


def _taxi_file(tmp_path: Path) -> Path:
    import gymnasium as gym
    import numpy as np

    import voxelhome  # noqa: F401
    from seapot.source import SourceKnowledge

    if "k" not in _TAXI:
        _TAXI["k"] = SourceKnowledge.from_model(gym.make("voxelhome/Taxi-v0").unwrapped, np.random.default_rng(0))
    path = tmp_path / "taxi.npz"
    _TAXI["k"].save(path)
    return path


@pytest.mark.parametrize("member, edit, fragment", [
    ("q", lambda a: a.__setitem__((3, 1), float("nan")), "'q' holds NaN"),
    ("value", lambda a: a.__setitem__(5, float("inf")), "'value' holds NaN or infinite"),
    ("reach_reward", lambda a: a.__setitem__(0, float("nan")), "'reach_reward' holds NaN"),
    ("sensor_values", lambda a: a.__setitem__((0, 0), float("-inf")), "'sensor_values' holds NaN"),
    ("source_policy", lambda a: a.__setitem__(7, 99), "'source_policy' holds action 99, outside 0..4"),
    ("source_policy", lambda a: a.__setitem__(7, -1), "'source_policy' holds action -1"),
    ("reach_next", lambda a: a.__setitem__(2, 10**9), "'reach_next' holds state 1000000000, outside 0..1999"),
    ("reach_count", lambda a: a.__setitem__(2, 0), "'reach_count' holds a count below 1"),
])
def test_npz_values_out_of_range_or_nan_are_refused_naming_the_member(tmp_path, member, edit, fragment):
    import numpy as np

    from seapot.exceptions import ArtifactError
    from seapot.source import SourceKnowledge

    good = _taxi_file(tmp_path)
    with np.load(good) as data:
        arrays = {n: np.array(data[n]) for n in data.files}
    edit(arrays[member])
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(ArtifactError) as info:  # was: loaded, then ran silently wrong
        SourceKnowledge.load(bad)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_npz_of_the_wrong_dtype_is_refused(tmp_path):
    import numpy as np

    from seapot.exceptions import ArtifactError
    from seapot.source import SourceKnowledge

    good = _taxi_file(tmp_path)
    with np.load(good) as data:
        arrays = {n: np.array(data[n]) for n in data.files}
    arrays["q"] = arrays["q"].astype(np.float32)
    np.savez(tmp_path / "f32.npz", **arrays)
    with pytest.raises(ArtifactError, match="member 'q' has dtype <f4; expected float64"):
        SourceKnowledge.load(tmp_path / "f32.npz")


def test_npz_sized_for_another_env_is_refused(tmp_path):
    import gymnasium as gym
    import numpy as np

    from seapot.exceptions import ArtifactError
    from seapot.source import SourceKnowledge

    good = _taxi_file(tmp_path)
    with pytest.raises(ArtifactError, match="made for another env"):
        SourceKnowledge.load(good, n_states=8000, n_actions=5)
    knowledge = SourceKnowledge.load(good, n_states=2000, n_actions=5)
    with pytest.raises(ArtifactError, match="has 2,000 states; the env has 8,000"):
        knowledge.fits(gym.make("voxelhome/Household-v0"))
    knowledge.fits(gym.make("voxelhome/Taxi-v0"))
    fl = SourceKnowledge.from_model(gym.make("FrozenLake-v1").unwrapped, np.random.default_rng(0))
    with pytest.raises(ArtifactError, match="another env"):
        fl.fits(gym.make("voxelhome/Taxi-v0"))


def test_a_scenario_agent_refuses_source_knowledge_of_another_env(tmp_path):
    import numpy as np

    from seapot.exceptions import ArtifactError
    from seapot.run.session import agent_for
    from seapot.scenario import load_scenario
    from seapot.source import SourceKnowledge

    sc = load_scenario(FIG1)
    other = SourceKnowledge.load(_taxi_file(tmp_path))
    with pytest.raises(ArtifactError, match="another env"):
        agent_for(sc, sc.make_env(), source=other)  # was: an agent on 2,000 states in a 100-state world
    assert isinstance(other.q, np.ndarray)


def test_npz_that_is_a_fifo_or_device_is_refused(tmp_path):
    from seapot.exceptions import ArtifactError
    from seapot.source import SourceKnowledge

    os.mkfifo(tmp_path / "k.npz")
    with pytest.raises(ArtifactError, match="not a regular file"):
        SourceKnowledge.load(tmp_path / "k.npz")
    with pytest.raises(ArtifactError, match="not a regular file"):
        SourceKnowledge.load("/dev/zero")


def test_learn_source_refuses_to_write_into_a_fifo(tmp_path):
    os.mkfifo(tmp_path / "k.npz")
    result = cli("learn-source", "--env", "FrozenLake-v1", "--episodes", "1", "--out", str(tmp_path / "k.npz"),
                 "--no-progress", timeout=30, memory=None)
    one_error_line(result, "--out", "not a regular file")  # was: learned, then blocked opening the FIFO to save
