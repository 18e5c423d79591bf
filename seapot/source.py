"""Source knowledge: what learning the source task leaves for SEAPoT to reuse, and its file.

Section 4 of the paper: while learning the source task the agent records the states reachable
from every state (for the n-step closure and the frontier of a sub-space) and the history of
its sensor readings in every state (for change detection); with the source policy, and its
value, that is all a transfer method may take into the target task. Every observed transition
also keeps its mean reward and whether it ended the episode, so a target-task model can start
as the source model and notice a transition that now ends or pays differently.
`SourceKnowledge` holds these as flat arrays and saves them to a single `.npz` file with a
format name and version, so a file that is not one fails with a message instead of a shape
error deep inside an agent.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from seapot.exceptions import ArtifactError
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
        """Write one compressed `.npz` file at exactly `path`."""
        header = {"format": FORMAT, "version": VERSION, "metadata": self.metadata}
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        with open(path, "wb") as f:
            np.savez_compressed(f, header=np.array(json.dumps(header, sort_keys=True)), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> SourceKnowledge:
        """Read a file written by `save`.

        Raises:
            ArtifactError: the file is missing, is not an npz archive, is not seapot source
                knowledge, has an unknown version, or its arrays do not fit together.
        """
        if not os.path.isfile(path):
            raise ArtifactError(f"{path}: no such file")
        if not zipfile.is_zipfile(path):
            raise ArtifactError(f"{path}: not a seapot source-knowledge file (those are {FORMAT} "
                                ".npz archives, as `seapot learn-source` writes them)")
        try:
            with np.load(path, allow_pickle=False) as data:
                header = _header(path, data)
                missing = [name for name in _ARRAYS if name not in data.files]
                if missing:
                    raise ArtifactError(f"{path}: source-knowledge file without {missing}")
                arrays = {name: data[name] for name in _ARRAYS}
        except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
            raise ArtifactError(f"{path}: not a seapot source-knowledge file (expected a "
                                f"{FORMAT} .npz archive; reading it failed: {exc})") from None
        except TypeError as exc:  # a corrupt header object
            raise ArtifactError(f"{path}: corrupt source-knowledge file ({exc})") from None
        knowledge = cls(**arrays, metadata=header.get("metadata", {}))
        knowledge._check(path)
        return knowledge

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
        if problems:
            raise ArtifactError(f"{path}: corrupt source-knowledge file: {problems[0]}")


def _header(path: str | os.PathLike, data: Any) -> dict[str, Any]:
    if "header" not in data.files:
        raise ArtifactError(f"{path}: an npz archive but not seapot source knowledge (it has no "
                            f"'header' entry; found {sorted(data.files)[:6]})")
    try:
        header = json.loads(str(data["header"]))
    except (ValueError, TypeError):
        raise ArtifactError(f"{path}: its 'header' entry is not JSON") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        got = header.get("format") if isinstance(header, dict) else header
        raise ArtifactError(f"{path}: format {got!r}, expected {FORMAT!r}")
    found = header.get("version")
    if isinstance(found, int) and not isinstance(found, bool) and 0 < found < VERSION:
        raise ArtifactError(f"{path}: source-knowledge version {found}, older than the version "
                            f"{VERSION} this seapot reads (version 2 added the reward and "
                            "episode end of every transition, which the old file lacks); "
                            "re-create it with `seapot learn-source` (or "
                            "`SourceKnowledge.from_model` for an exact source)")
    if found != VERSION:
        raise ArtifactError(f"{path}: source-knowledge version {header.get('version')!r}; this "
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
