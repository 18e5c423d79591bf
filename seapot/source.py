"""Source knowledge: what learning the source task leaves for SEAPoT to reuse, and its file.

Section 4 of the paper: while learning the source task the agent records the states reachable
from every state (for the n-step closure and the frontier of a sub-space) and the history of
its sensor readings in every state (for change detection); with the source policy, and its
value, that is all a transfer method may take into the target task. Every observed transition
also keeps its mean reward and whether it ended the episode, so a target-task model can start
as the source model and notice a transition that now ends or pays differently.
`SourceKnowledge` holds these as flat arrays and saves them to a single `.npz` file with a
format name and version, so a file that is not one fails with a message instead of a shape
error deep inside an agent. Loading bounds the file before it is read: a regular file only,
each member's declared size and .npy header (dtype, shape) checked before it is decompressed,
then its values (finite, indices in range) and, given the env's sizes, its shape
(docs/security.md).
"""

from __future__ import annotations

import json
import math
import os
import stat
import zipfile
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from seapot.exceptions import ArtifactError
from seapot.files import atomic_write
from seapot.mdp import TabularMDP
from seapot.rmax import RMaxAgent, RMaxConfig, run_episode

FORMAT = "seapot.source-knowledge"
VERSION = 2  # 2: reach_reward and reach_done, entries keyed by (pair, next state, done)
_ARRAYS = ("source_policy", "value", "q", "reach_ptr", "reach_next", "reach_count",
           "reach_reward", "reach_done", "sensor_ptr", "sensor_values")


@dataclass(frozen=True)
class SourceKnowledge:
    """The reusable result of learning a source task.

    Attributes:
        source_policy: int64 (S,) the learned policy (greedy in the learned model, without
            R-MAX's optimism; 0 where no action is known).
        value: float64 (S,) its value in the learned model.
        q: float64 (S, A) Q-values in the learned model (-inf for pairs never tried).
        reach_ptr: int64 (S * A + 1,) CSR row pointers over pairs p = s * A + a; the entries
            of pair p are [reach_ptr[p], reach_ptr[p + 1]).
        reach_next, reach_count, reach_reward, reach_done: one entry per observed outcome
            (pair, next state, done), sorted by pair, then next state, then done (False
            first). A next state reached both by a transition that ends the episode and by
            one that does not has two entries, as the two are worth differently.
            reach_next: int64 the next state.
            reach_count: int64 how often the outcome was observed.
            reach_reward: float64 the mean reward observed with it.
            reach_done: bool the transition ended the episode.
        sensor_ptr: int64 (S + 1,) readings of state s are sensor_values[ptr[s]:ptr[s+1]].
        sensor_values: float64 (N, F) every sensor reading, grouped by state, in time order.
        metadata: env_id, env_kwargs, seed, episodes, gamma, m, r_max (JSON-ready values).
    """

    source_policy: np.ndarray
    value: np.ndarray
    q: np.ndarray
    reach_ptr: np.ndarray
    reach_next: np.ndarray
    reach_count: np.ndarray
    reach_reward: np.ndarray
    reach_done: np.ndarray
    sensor_ptr: np.ndarray
    sensor_values: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return self.q.shape[0]

    @property
    def n_actions(self) -> int:
        return self.q.shape[1]

    def reachable(self, s: int, a: int) -> np.ndarray:
        """States observed after taking `a` in `s` (T(s, a, s') > 0 as far as seen).

        One per outcome, aligned with `reach_counts`, `reach_rewards` and `reach_dones`: a
        state appears twice when reached by an ending and by a non-ending transition.
        """
        return self.reach_next[self._row(s, a)]

    def reach_counts(self, s: int, a: int) -> np.ndarray:
        """How often each outcome of `reachable(s, a)` was observed."""
        return self.reach_count[self._row(s, a)]

    def reach_rewards(self, s: int, a: int) -> np.ndarray:
        """The mean reward observed with each outcome of `reachable(s, a)`."""
        return self.reach_reward[self._row(s, a)]

    def reach_dones(self, s: int, a: int) -> np.ndarray:
        """Whether each outcome of `reachable(s, a)` ended the episode."""
        return self.reach_done[self._row(s, a)]

    def _row(self, s: int, a: int) -> slice:
        p = s * self.n_actions + a
        return slice(int(self.reach_ptr[p]), int(self.reach_ptr[p + 1]))

    def adjacent(self, s: int) -> np.ndarray:
        """States adjacent to `s` under any action (Definition 3.1), sorted."""
        lo, hi = self.reach_ptr[s * self.n_actions], self.reach_ptr[(s + 1) * self.n_actions]
        return np.unique(self.reach_next[lo:hi])

    def as_mdp(self) -> TabularMDP:
        """The source model as padded (S, A, K) arrays: each outcome's probability from the
        reach counts, its mean reward and its end (padding has probability 0)."""
        S, A = self.n_states, self.n_actions
        lengths = np.diff(self.reach_ptr)
        K = max(int(lengths.max(initial=0)), 1)
        pair = np.repeat(np.arange(S * A), lengths)
        slot = np.arange(pair.size) - np.repeat(self.reach_ptr[:-1], lengths)
        totals = np.bincount(pair, self.reach_count, minlength=S * A)[pair]
        arrays = [np.zeros((S * A, K), dtype) for dtype in (np.int64, np.float64, np.float64, bool)]
        for out, values in zip(arrays, (self.reach_next, self.reach_count / totals, self.reach_reward,
                                        self.reach_done)):
            out[pair, slot] = values
        return TabularMDP(*(x.reshape(S, A, K) for x in arrays))

    def tried(self) -> np.ndarray:
        """bool (S, A): pairs with at least one observed transition."""
        return (np.diff(self.reach_ptr) > 0).reshape(self.n_states, self.n_actions)

    def sensor_history(self, s: int) -> np.ndarray:
        """The sensor readings recorded in state `s`, shape (n, F), oldest first."""
        return self.sensor_values[self.sensor_ptr[s]:self.sensor_ptr[s + 1]]

    # ---- building ---------------------------------------------------------------------------

    @classmethod
    def from_agent(cls, agent: RMaxAgent, history: SensorHistory,
                   metadata: dict[str, Any]) -> SourceKnowledge:
        """Collect the knowledge of a trained R-MAX agent and the sensor readings it met.

        The model's slots are already (s', done) outcomes; each entry's reward is the mean
        reward_sum / count of its slot.
        """
        m = agent.model
        s_count, a_count = m.n_states, m.n_actions
        used = m.count > 0
        pair = np.broadcast_to(np.arange(s_count * a_count).reshape(s_count, a_count, 1),
                               used.shape)[used]
        count = m.count[used]
        reach_ptr, nxt, weight, reward, done = _outcomes(
            pair, m.succ[used], m.done[used], count.astype(np.float64),
            m.reward_sum[used] / count, s_count, a_count)
        counts = np.rint(weight).astype(np.int64)
        sol = agent.exploit_solution()
        ptr, values = history.ragged()
        meta = {"gamma": agent.config.gamma, "m": agent.config.m,
                "r_max": agent.config.r_max, **metadata}
        return cls(sol.policy.astype(np.int64), sol.value, sol.q, reach_ptr, nxt, counts,
                   reward, done, ptr, values, meta)

    @classmethod
    def from_model(cls, env: Any, rng: np.random.Generator, *, gamma: float = 0.95,
                   visits: int = 100, readings: int = 5,
                   metadata: dict[str, Any] | None = None) -> SourceKnowledge:
        """The knowledge a perfect learner would take from the source world (an oracle).

        The source task is solved exactly from the env's true model; reachability is every
        outcome with positive probability from every state an agent can stand in (not wall
        cells), counted as if each pair had been tried `visits` times, with the model's reward
        and done (outcomes with equal next state and done merged, their reward weighted by
        probability); each state gets `readings` sensor readings drawn from the env's sensor
        model (its noise-free readings plus Gaussian `sensor_noise`, capped at `sensor_range`).
        The model, sensor and standable states come from the env's contract (docs/envs.md). Transfer experiments treat
        source learning as sunk cost (paper section 7); this removes its noise from them.
        """
        from seapot.envs.contract import contract
        from seapot.mdp import solve

        c = contract(env)
        mdp = c.model()
        sol = solve(mdp, gamma=gamma)
        S, A, K = mdp.next_state.shape
        # Only states an agent can stand in were "visited": the index also holds wall cells.
        standable = c.standable()
        pair = np.broadcast_to(np.arange(S * A).reshape(S, A, 1), (S, A, K))
        used = (mdp.prob > 0) & standable[:, None, None]
        ptr, nxt, weight, reward, done = _outcomes(
            pair[used], mdp.next_state[used], mdp.done[used], mdp.prob[used], mdp.reward[used],
            S, A)
        counts = np.maximum(np.rint(weight * visits), 1).astype(np.int64)
        sensor_ptr = np.zeros(S + 1, np.int64)
        np.cumsum(np.where(standable, readings, 0), out=sensor_ptr[1:])
        sensor = c.sensor
        if sensor is not None and readings > 0:
            true = np.repeat(sensor.readings(np.flatnonzero(standable)), readings, axis=0)
            noisy = true + sensor.noise * rng.standard_normal(true.shape)
            values = np.clip(noisy, 0.0, sensor.range)
        else:
            sensor_ptr = np.zeros(S + 1, np.int64)
            values = np.zeros((0, 1))
        meta = {"source": "exact model", "gamma": gamma, "visits": visits, "readings": readings,
                **(metadata or {})}
        value = np.where(standable, sol.value, 0.0)
        return cls(sol.policy.astype(np.int64), value, sol.q, ptr, nxt, counts, reward, done,
                   sensor_ptr, values, meta)

    # ---- file -------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike) -> None:
        """Write one compressed `.npz` file at exactly `path`, whole or not at all."""
        header = {"format": FORMAT, "version": VERSION, "metadata": self.metadata}
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        def write(tmp: str) -> None:
            with open(tmp, "wb") as f:
                np.savez_compressed(f, header=np.array(json.dumps(header, sort_keys=True)), **arrays)

        atomic_write(path, write)  # a killed learn-source leaves the old file, never a cut one

    @classmethod
    def load(cls, path: str | os.PathLike, *, n_states: int | None = None,
             n_actions: int | None = None, n_features: int | None = None) -> SourceKnowledge:
        """Read a file written by `save`, every member checked before it is used.

        Only a regular file of at most `MAX_FILE_BYTES` is opened as an archive (a FIFO or a
        device is refused without reading). Each member's declared uncompressed size and its
        .npy header (dtype and shape) are checked against the limits, and against each other,
        before a byte of it is decompressed; then its values (finite, indices in range,
        pointers monotone, counts positive). With `n_states`, `n_actions` or `n_features`
        given (the env's; `fits(env)` checks them too) a file sized for another env is refused.

        Raises:
            ArtifactError: one line naming the file (and the member at fault): missing, not a
                regular file, too large, not an npz archive, not seapot source knowledge, an
                unknown version, a member over its limits, or arrays that do not fit together.
        """
        arrays, header = _read_archive(path, n_states, n_actions)
        knowledge = cls(**arrays, metadata=header.get("metadata", {}))
        knowledge._check(path)
        knowledge._check_shape(path, n_states, n_actions, n_features)
        return knowledge

    def fits(self, env: Any, what: str = "source knowledge") -> None:
        """Raise ArtifactError unless this knowledge is sized for `env` (states, actions, sensor)."""
        from seapot.envs.contract import contract

        c = contract(env)
        sensor = c.sensor
        features = None
        if sensor is not None and self.sensor_values.shape[0]:
            features = int(np.asarray(sensor.readings(np.zeros(1, np.int64))).reshape(1, -1).shape[1])
        self._check_shape(what, c.n_states, int(env.action_space.n), features)

    def _check_shape(self, path: Any, n_states: int | None, n_actions: int | None,
                     n_features: int | None) -> None:
        if n_states is not None and self.n_states != n_states:
            raise ArtifactError(f"{path}: member 'q' has {self.n_states:,} states; the env has {n_states:,} "
                                "(the file was made for another env)")
        if n_actions is not None and self.n_actions != n_actions:
            raise ArtifactError(f"{path}: member 'q' has {self.n_actions} actions; the env has {n_actions} "
                                "(the file was made for another env)")
        if n_features is not None and self.sensor_values.shape[0] and self.sensor_values.shape[1] != n_features:
            raise ArtifactError(f"{path}: member 'sensor_values' has {self.sensor_values.shape[1]} sensor "
                                f"features a reading; the env has {n_features}")

    def _check(self, path: str | os.PathLike) -> None:
        s, a = self.q.shape if self.q.ndim == 2 else (-1, -1)
        problems = []
        if self.q.ndim != 2 or self.source_policy.shape != (s,) or self.value.shape != (s,):
            problems.append("policy, value and q shapes disagree")
        elif self.reach_ptr.shape != (s * a + 1,) or self.sensor_ptr.shape != (s + 1,):
            problems.append("pointer arrays do not match the state and action counts")
        elif (self.reach_ptr[-1] != self.reach_next.size
              or any(x.shape != self.reach_next.shape
                     for x in (self.reach_count, self.reach_reward, self.reach_done))
              or self.sensor_ptr[-1] != self.sensor_values.shape[0]):
            problems.append("pointer arrays do not match the data they point into")
        elif np.any(np.diff(self.reach_ptr) < 0) or np.any(np.diff(self.sensor_ptr) < 0):
            problems.append("pointer arrays are not monotone")
        elif self.reach_ptr[0] != 0 or self.sensor_ptr[0] != 0:
            problems.append("pointer arrays do not start at 0")
        if problems:
            raise ArtifactError(f"{path}: corrupt source-knowledge file: {problems[0]}")
        if s < 1 or a < 1:
            raise ArtifactError(f"{path}: member 'q' has shape {self.q.shape}; at least one state and action")
        bad = _first_bad(self.source_policy, 0, a - 1)
        if bad is not None:
            raise ArtifactError(f"{path}: member 'source_policy' holds action {bad}, outside 0..{a - 1}")
        bad = _first_bad(self.reach_next, 0, s - 1)
        if bad is not None:
            raise ArtifactError(f"{path}: member 'reach_next' holds state {bad}, outside 0..{s - 1}")
        if self.reach_count.size and self.reach_count.min() < 1:
            raise ArtifactError(f"{path}: member 'reach_count' holds a count below 1 (outcome probabilities "
                                "are count / total, so each must be in (0, 1])")
        for name in ("value", "reach_reward", "sensor_values"):
            x = getattr(self, name)
            if x.size and not np.isfinite(x).all():
                raise ArtifactError(f"{path}: member {name!r} holds NaN or infinite values")
        if self.q.size and (np.isnan(self.q).any() or np.isposinf(self.q).any()):
            raise ArtifactError(f"{path}: member 'q' holds NaN or +inf (only -inf, a pair never tried, is allowed)")


# Limits of a source-knowledge file (docs/security.md). The largest scenario world
# (2,000,000 states, 5 actions, 3 outcomes a pair) gives about 1 GB of arrays uncompressed.
MAX_FILE_BYTES = 2**31  # the .npz on disk
MAX_UNCOMPRESSED_BYTES = 2**31  # the declared sizes of all members together
MAX_HEADER_CHARS = 1_000_000  # the JSON header
MAX_MEMBERS = 32
_DTYPES = {"source_policy": ("i", 1), "value": ("f", 1), "q": ("f", 2), "reach_ptr": ("i", 1),
           "reach_next": ("i", 1), "reach_count": ("i", 1), "reach_reward": ("f", 1), "reach_done": ("b", 1),
           "sensor_ptr": ("i", 1), "sensor_values": ("f", 2), "header": ("U", 0)}
_NATIVE = {"i": np.int64, "f": np.float64, "b": np.bool_}


def _first_bad(x: np.ndarray, lo: int, hi: int) -> int | None:
    if not x.size:
        return None
    low, high = int(x.min()), int(x.max())
    return low if low < lo else high if high > hi else None


def _read_archive(path: str | os.PathLike, n_states: int | None = None, n_actions: int | None = None,
                  ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The checked arrays and header of a source-knowledge archive (see `SourceKnowledge.load`)."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(os.fspath(path), flags)
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise ArtifactError(f"{path}: cannot be opened ({getattr(exc, 'strerror', None) or exc})") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, device or socket)"
            raise ArtifactError(f"{path}: is {kind}; source knowledge is an .npz file")
        if st.st_size > MAX_FILE_BYTES:
            raise ArtifactError(f"{path}: is {st.st_size:,} bytes; source-knowledge files are at most "
                                f"{MAX_FILE_BYTES:,}")
        os.set_blocking(f.fileno(), True)
        if not zipfile.is_zipfile(f):
            raise ArtifactError(f"{path}: not a seapot source-knowledge file (those are {FORMAT} "
                                ".npz archives, as `seapot learn-source` writes them)")
        _check_directory(path, f)
        f.seek(0)
        try:
            with zipfile.ZipFile(f) as archive:
                members = _members(path, archive)
                header = _header(path, {"header": _member(path, archive, members["header"], "header")},
                                 list(members))
                missing = [name for name in _ARRAYS if name not in members]
                if missing:
                    raise ArtifactError(f"{path}: source-knowledge file without {missing}")
                arrays = _arrays(path, archive, members, n_states, n_actions)
        except (ValueError, OSError, zipfile.BadZipFile, EOFError, NotImplementedError) as exc:
            if isinstance(exc, ArtifactError):
                raise
            raise ArtifactError(f"{path}: not a seapot source-knowledge file (expected a "
                                f"{FORMAT} .npz archive; reading it failed: {str(exc)[:200]})") from None
    return arrays, header


def _check_directory(path: Any, f: Any) -> None:
    """Refuse an archive whose central directory lists too many members or is too large,
    before `zipfile` builds an object for each (its end record says, zip64 included)."""
    end_record = getattr(zipfile, "_EndRecData", None)
    if end_record is None:
        return
    f.seek(0)
    record = end_record(f)
    if record is None:
        return
    entries, size = record[zipfile._ECD_ENTRIES_TOTAL], record[zipfile._ECD_SIZE]
    if entries > MAX_MEMBERS or size > MAX_MEMBERS * 1024:
        raise ArtifactError(f"{path}: an archive of {entries:,} members ({size:,}-byte directory); source "
                            f"knowledge has {len(_ARRAYS) + 1}")


def _arrays(path: Any, archive: zipfile.ZipFile, members: dict[str, zipfile.ZipInfo],
            n_states: int | None, n_actions: int | None) -> dict[str, np.ndarray]:
    """The arrays, read in an order that fixes each one's shape before it is decompressed:
    q gives (S, A) (checked against the env's, when given), the pointer arrays the entries."""
    def read(name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
        return _member(path, archive, members[name], name, shape)

    out = {"q": read("q", (n_states, n_actions))}
    S, A = out["q"].shape
    out["source_policy"] = read("source_policy", (S,))
    out["value"] = read("value", (S,))
    out["reach_ptr"] = read("reach_ptr", (S * A + 1,))
    out["sensor_ptr"] = read("sensor_ptr", (S + 1,))
    n = int(out["reach_ptr"][-1]) if out["reach_ptr"].size else 0
    m = int(out["sensor_ptr"][-1]) if out["sensor_ptr"].size else 0
    for name in ("reach_next", "reach_count", "reach_reward", "reach_done"):
        out[name] = read(name, (n,))
    out["sensor_values"] = read("sensor_values", (m, None))
    return {name: out[name] for name in _ARRAYS}


def _members(path: Any, archive: zipfile.ZipFile) -> dict[str, zipfile.ZipInfo]:
    """Member name (without .npy) -> info, after the declared sizes are checked."""
    infos = archive.infolist()
    if len(infos) > MAX_MEMBERS:
        raise ArtifactError(f"{path}: an archive of {len(infos):,} members; source knowledge has {len(_ARRAYS) + 1}")
    members: dict[str, zipfile.ZipInfo] = {}
    total = 0
    for info in infos:
        name = info.filename.removesuffix(".npy")
        if name in members:
            raise ArtifactError(f"{path}: member {name!r} appears twice")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            raise ArtifactError(f"{path}: member {name!r} uses compression {info.compress_type}; "
                                "np.savez writes stored or deflated members")
        total += info.file_size
        if info.file_size > MAX_UNCOMPRESSED_BYTES or total > MAX_UNCOMPRESSED_BYTES:
            raise ArtifactError(f"{path}: member {name[:60]!r} declares {info.file_size:,} bytes uncompressed "
                                f"({total:,} so far); source-knowledge files hold at most {MAX_UNCOMPRESSED_BYTES:,}")
        members[name] = info
    if "header" not in members:
        raise ArtifactError(f"{path}: an npz archive but not seapot source knowledge (it has no "
                            f"'header' entry; found {sorted(members)[:6]})")
    return members


def _member(path: Any, archive: zipfile.ZipFile, info: zipfile.ZipInfo, name: str,
            expect: tuple[int | None, ...] | None = None) -> np.ndarray:
    """One .npy member: its header checked (dtype, shape, and their size against the declared
    uncompressed size) before its data is decompressed, then read exactly."""
    kind, ndim = _DTYPES[name]
    with archive.open(info) as f:
        try:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f, max_header_size=10_000)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(f, max_header_size=10_000)
            else:
                raise ValueError(f"npy format version {version}")
        except ValueError as exc:
            raise ArtifactError(f"{path}: member {name!r} is not a readable .npy array ({str(exc)[:120]})") from None
        if dtype.kind != kind or dtype.hasobject or (kind != "U" and dtype.itemsize != (1 if kind == "b" else 8)):
            want = {"i": "int64", "f": "float64", "b": "bool", "U": "a unicode string"}[kind]
            raise ArtifactError(f"{path}: member {name!r} has dtype {dtype.str}; expected {want}")
        if len(shape) != ndim:
            raise ArtifactError(f"{path}: member {name!r} has shape {shape}; expected {ndim} dimension(s)")
        if expect is not None and any(e is not None and e != got for e, got in zip(expect, shape)):
            want = "(" + ", ".join("any" if e is None else f"{e:,}" for e in expect) + ")"
            if name == "q":
                raise ArtifactError(f"{path}: member 'q' has shape {shape} (states, actions); the env needs "
                                    f"{want}: the file was made for another env")
            raise ArtifactError(f"{path}: corrupt source-knowledge file: member {name!r} has shape {shape}; "
                                f"expected {want}")
        if kind == "U" and dtype.itemsize // 4 > MAX_HEADER_CHARS:
            raise ArtifactError(f"{path}: member {name!r} is {dtype.itemsize // 4:,} characters; at most "
                                f"{MAX_HEADER_CHARS:,}")
        count = math.prod(shape)
        nbytes = count * dtype.itemsize
        if f.tell() + nbytes != info.file_size:
            raise ArtifactError(f"{path}: member {name!r} declares shape {shape} of {dtype.str} ({nbytes:,} bytes), "
                                f"which does not match its size in the archive ({info.file_size:,} bytes)")
        data = f.read(nbytes)
        if len(data) != nbytes:
            raise ArtifactError(f"{path}: member {name!r} is truncated")
    array = np.frombuffer(data, dtype=dtype, count=count).reshape(shape, order="F" if fortran else "C")
    if kind == "U":
        return np.array(array)
    return np.ascontiguousarray(array, dtype=_NATIVE[kind])


def _header(path: str | os.PathLike, data: Any, files: list[str]) -> dict[str, Any]:
    if "header" not in data:
        raise ArtifactError(f"{path}: an npz archive but not seapot source knowledge (it has no "
                            f"'header' entry; found {sorted(files)[:6]})")
    try:
        header = json.loads(str(data["header"]))
    except (ValueError, TypeError, RecursionError):
        raise ArtifactError(f"{path}: its 'header' entry is not JSON") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        got = header.get("format") if isinstance(header, dict) else header
        raise ArtifactError(f"{path}: format {str(got)[:80]!r}, expected {FORMAT!r}")
    if not isinstance(header.get("metadata", {}), dict):
        raise ArtifactError(f"{path}: its header's metadata is not a JSON object")
    found = header.get("version")
    if isinstance(found, int) and not isinstance(found, bool) and 0 < found < VERSION:
        raise ArtifactError(f"{path}: source-knowledge version {found}, older than the version "
                            f"{VERSION} this seapot reads (version 2 added the reward and "
                            "episode end of every transition, which the old file lacks); "
                            "re-create it with `seapot learn-source` (or "
                            "`SourceKnowledge.from_model` for an exact source)")
    if found != VERSION:
        raise ArtifactError(f"{path}: source-knowledge version {json.dumps(header.get('version'))[:40]}; this "
                            f"seapot reads version {VERSION}")
    return header


def _outcomes(pair: np.ndarray, nxt: np.ndarray, done: np.ndarray, weight: np.ndarray,
              reward: np.ndarray, n_states: int, n_actions: int,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Merge outcomes with equal (pair, next, done) into sorted CSR entries.

    `weight` is a probability or a count and `reward` each outcome's mean reward. Returns
    (ptr, next, summed weight, weighted mean reward, done). The mean is taken as an offset
    from the group's first reward, so a group whose rewards are all equal keeps that reward
    exactly (a plain sum(w * r) / sum(w) can round: (1/3) * -100 / (1/3) is -99.99999999999999).
    """
    key = (pair.astype(np.int64) * n_states + nxt) * 2 + done
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    total = np.bincount(inverse, weights=weight, minlength=uniq.size)
    ref = reward[first]
    mean = ref + np.bincount(inverse, weights=weight * (reward - ref[inverse]),
                             minlength=uniq.size) / total
    ptr = np.zeros(n_states * n_actions + 1, np.int64)
    np.cumsum(np.bincount(uniq // (2 * n_states), minlength=n_states * n_actions), out=ptr[1:])
    return ptr, (uniq // 2) % n_states, total, mean, (uniq % 2).astype(bool)


class SensorHistory:
    """Sensor readings per state as they arrive, kept flat; `ragged()` groups them by state."""

    def __init__(self, n_states: int, capacity: int = 4096) -> None:
        self.n_states = int(n_states)
        self._states = np.zeros(capacity, np.int64)
        self._values: np.ndarray | None = None  # (capacity, F), F fixed by the first reading
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def add(self, state: int, features: np.ndarray) -> None:
        if self._values is None:
            self._values = np.zeros((self._states.shape[0], len(features)))
        if self._n == self._states.shape[0]:
            self._states = np.concatenate([self._states, np.zeros_like(self._states)])
            self._values = np.concatenate([self._values, np.zeros_like(self._values)])
        self._states[self._n] = state
        self._values[self._n] = features
        self._n += 1

    def ragged(self) -> tuple[np.ndarray, np.ndarray]:
        """(ptr (S + 1,), values (N, F)): readings grouped by state, each group in time order."""
        n_states = self.n_states
        states = self._states[:self._n]
        values = self._values[:self._n] if self._values is not None else np.zeros((0, 0))
        order = np.argsort(states, kind="stable")
        ptr = np.zeros(n_states + 1, np.int64)
        np.cumsum(np.bincount(states, minlength=n_states), out=ptr[1:])
        return ptr, np.ascontiguousarray(values[order])


def learn_source(
    env: Any,
    adapter: Any,
    episodes: int,
    rng: np.random.Generator,
    config: RMaxConfig = RMaxConfig(),
    metadata: dict[str, Any] | None = None,
    on_episode: Callable[[int, Any, RMaxAgent], None] | None = None,
) -> SourceKnowledge:
    """Learn the source task with R-MAX and return its knowledge.

    Args:
        env: the source task.
        adapter: its `seapot.adapter.StateAdapter`.
        episodes: how many learning episodes.
        rng: all randomness of the run.
        config: R-MAX hyper-parameters.
        metadata: recorded in the artifact (env id, seed, ...).
        on_episode: called after each episode with (index, EpisodeResult, agent), e.g. to
            advance a progress bar.
    """
    agent = RMaxAgent(adapter.n_states, adapter.n_actions, config)
    history = SensorHistory(adapter.n_states)
    for i in range(episodes):
        result = run_episode(env, agent, adapter, rng, on_state=history.add, episode=i)
        if on_episode is not None:
            on_episode(i, result, agent)
    return SourceKnowledge.from_agent(agent, history, {"episodes": episodes, **(metadata or {})})
