"""ChangeMonitor's primed detectors are shared by the monitors of one source (the runs of an
experiment): a pose primed from saved rows reads exactly as one primed afresh."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from seapot.change import ChangeMonitor
from seapot.changepoint import DetectorBank, DetectorSettings
from seapot.target_model import Verdict


def _source(seed=0):
    rng = np.random.default_rng(seed)
    S = 12
    histories = {s: 2.0 + 0.3 * s + 0.1 * rng.standard_normal(int(rng.integers(0, 6))) for s in range(S)}
    return _Source(n_states=S, n_actions=1, sensor_values=np.zeros(S),
                   sensor_history=lambda s: histories[s][:, None])


class _Source(SimpleNamespace):
    """A stand-in source knowledge that, like the real one, can be weakly referenced."""

    __slots__ = ("__weakref__",)


def _readings(monitor, seed=1):
    rng = np.random.default_rng(seed)
    out = []
    for t in range(200):
        s = int(rng.integers(12))
        x = 2.0 + 0.3 * s + (1.5 if t > 120 and s % 3 == 0 else 0.0) + 0.1 * rng.standard_normal()
        change = monitor.check(0, 0, s, False, np.array([x]), Verdict.EXPECTED)
        out.append((s, monitor.probability(s), change))
    return out


def test_a_second_monitor_of_a_source_reads_as_the_first(monkeypatch):
    source = _source()
    slices = SimpleNamespace(k=1, pose_states=lambda s: np.array([s]))
    first = ChangeMonitor(source, slices, ("bocpd",), DetectorSettings())
    fresh = _readings(first)
    assert any(c is not None for _, _, c in fresh)  # the shift is seen
    primed = []
    real = DetectorBank.prime
    monkeypatch.setattr(DetectorBank, "prime", lambda self, *a: (primed.append(a[0]), real(self, *a)))
    second = ChangeMonitor(source, slices, ("bocpd",), DetectorSettings())
    assert _readings(second) == fresh
    assert not primed  # every pose came from the first monitor's rows
    n = len(first.detector)
    assert len(second.detector) == n
    for s in first.detector.states().tolist():
        for ours, theirs in zip(first.detector.rows(s), second.detector.rows(s)):
            assert np.array_equal(ours, theirs)
    other = ChangeMonitor(source, slices, ("bocpd",), DetectorSettings(threshold=0.6))
    _readings(other)
    assert primed  # other settings prime afresh


def test_a_source_without_weak_references_primes_every_monitor_afresh():
    source = SimpleNamespace(**vars(_source()))
    slices = SimpleNamespace(k=1, pose_states=lambda s: np.array([s]))
    runs = [_readings(ChangeMonitor(source, slices, ("bocpd",), DetectorSettings())) for _ in range(2)]
    assert runs[0] == runs[1]
