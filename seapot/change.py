"""Change detection (paper section 3.1, Algorithm 1's ChangeDetect): where the world changed.

Two signals, each selectable:
- "bocpd": the paper's. Every visited state's sensor reading goes to a Bayesian online
  changepoint detector primed with the source task's readings there; a detected changepoint
  is a change seen at that state (from afar, too: the distance sensor sees a new sofa).
- "model": the target model's verdict. A transition the source never saw from its pair, or
  one that now ends the episode or pays differently, is a change where it led.
  This is what finds a change in an env with no sensor (FrozenLake's new hole).

The monitor also keeps the states where a change was seen (every task slice of the pose).

The contract of a change signal (tests/test_plugin_contracts.py checks it): the "bocpd"
signal is a detector (`seapot.changepoint.BOCPD`, one `DetectorBank` slot, or a pose watched
by `ChangeMonitor.watch`) primed with the source's readings; every reading gives a
probability in [0, 1] and whether a change is reported. It reports none in a stream
stationary at the source's readings, and reports one within a few readings (`confirm` to
`window`) once they shift. `check` returns the `Change` at the state whose readings shifted
(for "model": at the new outcome, once per outcome), else None; the agent extracts a
sub-space there.
"""

from __future__ import annotations

import weakref
from typing import NamedTuple

import numpy as np

from seapot.changepoint import DetectorBank, DetectorSettings
from seapot.experience import TaskSlices
from seapot.target_model import Verdict

SIGNALS = ("bocpd", "model")

_PRIMED: dict[int, dict] = {}  # id(source) -> settings -> state -> primed rows, while the source lives


def _primed_rows(source, settings: DetectorSettings) -> dict:
    """The primed detector rows of this source under these settings, shared by every monitor
    of the process (the runs of an experiment), dropped with the source."""
    key = id(source)
    if key not in _PRIMED:
        try:
            weakref.finalize(source, _PRIMED.pop, key, None)
        except TypeError:  # a source that cannot be followed (no weak references): not shared
            return {}
        _PRIMED[key] = {}
    return _PRIMED[key].setdefault(settings, {})


class Change(NamedTuple):
    """A change seen: which signal, at which state, how sure, and whether the view opened up."""

    signal: str
    state: int
    probability: float
    opened: bool = False  # the sensor reads farther than before: something was removed


class ChangeMonitor:
    """Owns the change signals and the record of where changes were seen.

    Args:
        source: the source task's `SourceKnowledge` (sensor readings per state).
        slices: the task slices (one detector per pose: the sensor cannot tell slices apart).
        signals: which signals may report a change.
        settings: the sensor detectors' settings (None: no sensor detection).
    """

    def __init__(self, source, slices: TaskSlices, signals: tuple[str, ...],
                 settings: DetectorSettings | None) -> None:
        self.source, self.slices, self.signals = source, slices, tuple(signals)
        use_bocpd = "bocpd" in self.signals and settings is not None
        # A vector sensor (F readings a step: MiniGrid's rays or view) gets one detector per
        # pose and component, keyed pose * F + j; a change in any component is a change at
        # the pose. One component (voxelhome's distance) is the paper's per-pose detector.
        width = source.sensor_values.shape[1] if source.sensor_values.ndim == 2 else 1
        self.width = max(int(width), 1)
        self._lanes = np.arange(self.width, dtype=np.int64)
        n_keys = (source.n_states // slices.k) * self.width
        self.detector = DetectorBank(settings, n_states=n_keys) if use_bocpd else None
        # state -> its primed detector rows (or () for no readings), shared by every monitor
        # of this source and these settings in the process: the runs of an experiment.
        self._primed = _primed_rows(source, settings) if use_bocpd else {}
        self.changed: set[int] = set()
        self.acknowledged: set[tuple[int, int, int, bool]] = set()
        self.last_probability: dict[int, float] = {}
        self.recent: dict[int, float] = {}  # pose -> moving average of its readings

    def watch(self, state: int, features: np.ndarray) -> bool:
        """Feed a state's sensor reading to its pose's detector; True if it detects a change."""
        if self.detector is None or len(features) == 0:
            return False
        if self.width > 1:
            return self._watch_vector(state, features)
        pose = state // self.slices.k
        if pose not in self.detector:
            self._prime(pose, state)
        x = float(features[0])
        reading = self.detector.update(pose, x)
        self.last_probability[int(state)] = float(reading.probability)
        self._before = self.recent.get(pose, x)  # what this pose read lately, for `_opened`
        self.recent[pose] = 0.8 * self._before + 0.2 * x
        return bool(reading.detected)

    def _prime(self, pose: int, state: int) -> None:
        """Prime the pose's detector with the source's readings at `state` (the first state of
        the pose met), from the rows saved when another run of this source primed it."""
        rows = self._primed.get(state)
        if rows is None:
            history = self.source.sensor_history(state)
            rows = ()
            if len(history):
                self.detector.prime(pose, history[:, 0])
                rows = self.detector.rows(pose)
            self._primed[state] = rows
        elif rows:
            self.detector.set_rows(pose, rows)

    def _watch_vector(self, state: int, features: np.ndarray) -> bool:
        """`watch` for a vector sensor: every component to its own detector (key pose * F + j)."""
        pose = state // self.slices.k
        keys = pose * self.width + self._lanes
        if pose * self.width not in self.detector:
            history = self.source.sensor_history(state)
            if len(history):
                self.detector.prime_many({int(key): history[:, j] for j, key in enumerate(keys)})
        x = np.asarray(features, dtype=np.float64)
        if self.width <= 8:  # a few components: single updates cost less than a batch's set-up
            out = [self.detector.update(int(key), float(v)) for key, v in zip(keys, x)]
            probability, detected = max(r.probability for r in out), any(r.detected for r in out)
        else:
            readings = self.detector.update_many(keys, x)
            probability, detected = readings.probability.max(), readings.detected.any()
        self.last_probability[int(state)] = float(probability)
        self._before = self.recent.get(pose, x)
        self.recent[pose] = 0.8 * self._before + 0.2 * x
        return bool(detected)

    def check(self, s: int, a: int, s2: int, done: bool, features: np.ndarray,
              verdict: Verdict) -> Change | None:
        """The change a transition shows, if any.

        A change that ended the episode (a new hole) is placed where the agent came from: that
        is where it will next need to act differently.
        """
        if self.watch(s2, features):
            self._mark(s2)
            return Change("bocpd", int(s2), self.last_probability[int(s2)], self._opened(s2, features))
        if "model" in self.signals and verdict in (Verdict.NEW_SUCCESSOR, Verdict.NEW_ARRIVAL):
            key = (int(s), int(a), int(s2), bool(done))
            if key not in self.acknowledged:  # one alarm per new outcome
                self.acknowledged.add(key)
                self._mark(s)
                self._mark(s2)
                return Change("model", int(s) if done else int(s2), 1.0)
        return None

    def _opened(self, state: int, features: np.ndarray) -> bool:
        """Whether the reading is well above what was read here before: in the source, or
        lately (an obstacle added, then taken away again)."""
        history = self.source.sensor_history(state)
        if not len(history):
            return False
        if self.width > 1:  # any component reads farther (rays; for a view, a larger code)
            before = np.minimum(history.mean(axis=0), self._before)
            return bool(np.any(features > before + np.maximum(3.0 * history.std(axis=0), 1e-6)))
        before = min(float(history[:, 0].mean()), self._before)
        return bool(features[0] > before + max(3.0 * history[:, 0].std(), 1e-6))

    def probability(self, state: int) -> float:
        """The change probability of `state`'s latest sensor reading (0 if never read)."""
        return float(self.last_probability.get(int(state), 0.0))

    def _mark(self, state: int) -> None:
        self.changed.update(self.slices.pose_states(int(state)).tolist())
