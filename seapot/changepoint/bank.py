"""A bank of online changepoint detectors, one per watched state, updated in one compiled loop.

SEAPoT runs change detection "in each state in the environment" (paper section 3.1): the
agent feeds each visited state's sensor reading to that state's detector. With tens of
thousands of states, a Python object per state would cost memory for states never
visited and interpreter time per reading; the bank instead keeps every state's
run-length posterior in shared arrays, gives a state a slot on its first reading, and
updates any batch of (state, reading) pairs, in order, in one numba call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from seapot.changepoint import _kernels as k
from seapot.changepoint.bocpd import ChangeReading
from seapot.changepoint.defaults import DetectorSettings
from seapot.changepoint.store import RunLengthStore
from seapot.exceptions import ConfigError


class BankReadings(NamedTuple):
    """`ChangeReading` fields for a batch of readings, one array entry per reading.

    Attributes:
        probability: Change probability after each reading.
        detected: Whether each reading reported a change at its state.
        run_length: Likeliest readings since that change at its state.
    """

    probability: np.ndarray
    detected: np.ndarray
    run_length: np.ndarray


class DetectorBank:
    """One online changepoint detector per state, sharing settings and storage.

    A state's detector starts empty on its first reading, or from a source-task history
    given to `prime`. Memory is ``32 * run_cap + 24`` bytes per state seen (536 bytes with
    the defaults) plus 8 bytes per state index up to the largest one seen.

    Args:
        settings: Hyper-parameters shared by every state's detector.
        n_states: Number of states, if known (preallocates the index; states may still
            be any non-negative int).

    Attributes:
        settings: The hyper-parameters.
    """

    def __init__(self, settings: DetectorSettings | None = None, n_states: int = 0) -> None:
        self.settings = settings if settings is not None else DetectorSettings()
        self._store = RunLengthStore(self.settings, capacity=1024)
        self._slot_of = np.full(max(0, int(n_states)), -1, dtype=np.int64)
        self._scratch = k.new_scratch(self.settings.run_cap)

    def update(self, state: int, x: float) -> ChangeReading:
        """Take one reading at one state.

        Args:
            state: Non-negative state index.
            x: The reading, in sensor units.

        Returns:
            That state's change probability, whether it reports a change now, and its age.

        Raises:
            ConfigError: If the state is negative or the reading is not finite.
        """
        if not math.isfinite(x):
            raise ConfigError(f"reading {x!r} at state {state}: expected a finite number")
        slot = self._slot(state)  # first: a new state may grow the store (new arrays)
        s = self._store
        p, r, fired, _ = k.update_one(s.post, s.meta, slot, float(x), s.cfg,
                                      s.table, self.settings.confirm, self.settings.window,
                                      self._scratch)
        return ChangeReading(p, fired, r)

    def update_many(self, states: ArrayLike, xs: ArrayLike) -> BankReadings:
        """Take readings ``xs[j]`` at states ``states[j]``, in order (a state may repeat).

        Args:
            states: Non-negative state indices.
            xs: Readings, one per state index.

        Returns:
            The results of each reading, as arrays.

        Raises:
            ConfigError: On negative states, non-finite readings or mismatched lengths.
        """
        xs = np.ascontiguousarray(xs, dtype=float).ravel()
        slots = self._slots(states)
        if slots.size != xs.size:
            raise ConfigError(f"update_many: {slots.size} states but {xs.size} readings")
        if not np.all(np.isfinite(xs)):
            raise ConfigError("update_many: every reading must be a finite number")
        n = xs.size
        out = BankReadings(np.empty(n), np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.int64))
        s = self._store
        k.update_batch(s.post, s.meta, slots, xs, s.cfg, s.table, self.settings.confirm,
                       self.settings.window, out.probability, out.run_length, out.detected,
                       np.empty(n))
        return out

    def prime(self, state: int, history: ArrayLike) -> None:
        """Start a state from its source-task readings, taken as one regime.

        The first target reading that differs from the history is then surprising at
        once. Priming again replaces whatever the state had seen.

        Args:
            state: Non-negative state index.
            history: That state's earlier readings (may be empty: the state starts empty).

        Raises:
            ConfigError: If the state is negative or a reading is not finite.
        """
        history = np.asarray(history, dtype=float).ravel()
        if not np.all(np.isfinite(history)):
            raise ConfigError(f"history of state {state}: every reading must be a finite number")
        self._store.prime(self._slot(state), history)

    def rows(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the state's detector (its posterior and bookkeeping rows), for `set_rows`."""
        slot = int(self._slot_of[state])
        return self._store.post[slot].copy(), self._store.meta[slot].copy()

    def set_rows(self, state: int, rows: tuple[np.ndarray, np.ndarray]) -> None:
        """Give the state a detector saved by `rows`: priming again from the same history
        gives the same rows, and copying them back costs two array writes where priming
        costs a dozen small numpy operations (a run primes every pose it meets, 2,500 in the
        household)."""
        if 0 <= state < self._slot_of.size and self._slot_of[state] < 0:
            slot = self._slot_of[state] = self._store.take()
        else:
            slot = self._slot(state)
        self._store.post[slot], self._store.meta[slot] = rows

    def prime_many(self, histories: Mapping[int, ArrayLike]) -> None:
        """`prime` every state of a mapping ``state -> history``, in one vectorised pass.

        Args:
            histories: Source-task readings per state.

        Raises:
            ConfigError: If a state is negative or a reading is not finite.
        """
        if not histories:
            return
        states = np.fromiter(histories.keys(), dtype=np.int64, count=len(histories))
        parts = [np.asarray(h, dtype=float).ravel() for h in histories.values()]
        counts = np.array([h.size for h in parts], dtype=np.int64)
        flat = np.concatenate(parts)
        if not np.all(np.isfinite(flat)):
            raise ConfigError("prime_many: every reading must be a finite number")
        owner = np.repeat(np.arange(states.size), counts)
        sums = np.bincount(owner, weights=flat, minlength=states.size)
        means = np.divide(sums, counts, out=np.zeros(states.size), where=counts > 0)
        sq_devs = np.bincount(owner, weights=(flat - means[owner]) ** 2, minlength=states.size)
        self._store.prime_summary(self._slots(states), counts, means, sq_devs)

    def reset(self, state: int) -> None:
        """Forget a state's readings; its next reading starts it afresh (no baseline)."""
        if state in self:
            self._store.reset(int(self._slot_of[state]))

    def accept(self, state: int) -> None:
        """Adopt the state's current regime as its baseline, for example after adapting.

        A change it already reported stops counting as recent, and the state is armed to
        report the next change.
        """
        if state in self:
            self._store.accept(int(self._slot_of[state]))

    def run_length_posterior(self, state: int) -> tuple[np.ndarray, np.ndarray]:
        """The state's posterior over its current run length.

        Returns:
            ``(run_lengths, probabilities)``; both empty for a state never seen.
        """
        if state not in self:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        return self._store.run_length_posterior(int(self._slot_of[state]))

    def states(self) -> np.ndarray:
        """The states seen so far, sorted."""
        return np.flatnonzero(self._slot_of >= 0)

    def nbytes(self) -> int:
        """Bytes held for the states seen (posteriors and the state index)."""
        return self._store.nbytes() + self._slot_of.nbytes

    def __contains__(self, state: object) -> bool:
        return (isinstance(state, (int, np.integer)) and 0 <= state < self._slot_of.size
                and self._slot_of[state] >= 0)

    def __len__(self) -> int:
        return self._store.size

    def _slot(self, state: int) -> int:
        if 0 <= state < self._slot_of.size:
            slot = self._slot_of[state]
            if slot >= 0:
                return int(slot)
        return int(self._slots(np.array([state]))[0])

    def _slots(self, states: ArrayLike) -> np.ndarray:
        """Slots of the states, giving new states a fresh slot each."""
        states = np.asarray(states).ravel()
        if states.size and (not np.issubdtype(states.dtype, np.integer) or states.min() < 0):
            raise ConfigError(
                f"states must be non-negative ints, got dtype {states.dtype} "
                f"with minimum {states.min()!r}"
            )
        states = states.astype(np.int64, copy=False)
        if states.size and states.max() >= self._slot_of.size:
            grown = np.full(max(int(states.max()) + 1, 2 * self._slot_of.size), -1, dtype=np.int64)
            grown[: self._slot_of.size] = self._slot_of
            self._slot_of = grown
        slots = self._slot_of[states]
        new = np.unique(states[slots < 0])
        if new.size:
            self._slot_of[new] = self._store.allocate(new.size)
            slots = self._slot_of[states]
        return slots
