"""The detector bank: one detector per state, equal to separate detectors, primed from a source."""

from __future__ import annotations

import numpy as np
import pytest

from seapot.changepoint import BOCPD, DetectorBank, DetectorSettings
from seapot.exceptions import ConfigError


def _interleaved(rng, n_states, per_state, change_at=None):
    """Readings of several states in a random visiting order.

    State s reads 0.5 + s % 10 cells, and from its reading number ``change_at`` on, 5
    cells more (modulo the 11 levels).
    """
    states = rng.permutation(np.repeat(np.arange(n_states), per_state))
    order = np.zeros_like(states)
    seen = {}
    for j, s in enumerate(states):
        order[j] = seen.get(s, 0)
        seen[s] = order[j] + 1
    level = 0.5 + (states % 10).astype(float)
    if change_at is not None:
        level = np.where(order >= change_at, 0.5 + (states % 10 + 5) % 11, level)
    return states, level + 0.1 * rng.standard_normal(states.size), order


def test_bank_equals_one_detector_per_state():
    rng = np.random.default_rng(0)
    states, xs, _ = _interleaved(rng, 7, 40, change_at=25)
    bank = DetectorBank()
    got = bank.update_many(states, xs)
    for s in range(7):
        mine = states == s
        alone = BOCPD().fit(xs[mine])
        np.testing.assert_array_equal(got.probability[mine], alone.probabilities_)
        np.testing.assert_array_equal(got.detected[mine], alone.detected_)
        np.testing.assert_array_equal(got.run_length[mine], alone.run_lengths_)


def test_update_and_update_many_agree():
    rng = np.random.default_rng(1)
    states, xs, _ = _interleaved(rng, 5, 30, change_at=12)
    one, many = DetectorBank(), DetectorBank()
    singles = [one.update(int(s), float(x)) for s, x in zip(states, xs)]
    batch = many.update_many(states, xs)
    assert [r.probability for r in singles] == batch.probability.tolist()
    assert [r.detected for r in singles] == batch.detected.tolist()


def test_each_state_detects_its_own_change_once():
    rng = np.random.default_rng(2)
    states, xs, order = _interleaved(rng, 50, 30, change_at=15)
    out = DetectorBank().update_many(states, xs)
    fired_states = states[out.detected]
    assert sorted(fired_states.tolist()) == list(range(50))  # every state, once
    assert np.all(order[out.detected] - 15 <= 3)
    assert np.all(order[out.detected] >= 15)


def test_memory_follows_the_states_seen():
    bank = DetectorBank()
    bank.update_many(np.array([5, 60_000, 123]), np.array([1.5, 2.5, 3.5]))
    assert len(bank) == 3
    assert bank.states().tolist() == [5, 123, 60_000]
    per_state = 32 * bank.settings.run_cap + 24
    assert bank.nbytes() == 3 * per_state + 8 * 60_001
    assert 7 not in bank and 123 in bank


def test_primed_state_flags_the_first_readings_that_differ():
    rng = np.random.default_rng(3)
    bank = DetectorBank(n_states=100)
    history = {s: 5.5 + 0.1 * rng.standard_normal(20) for s in range(100)}
    bank.prime_many(history)
    first = bank.update(42, 0.5)
    second = bank.update(42, 0.55)
    assert not first.detected and second.detected
    assert second.run_length == 2
    # Other states saw nothing new.
    assert not any(bank.update(s, 5.5 + 0.1 * rng.standard_normal()).detected for s in range(42))


def test_no_false_alarm_across_many_primed_states():
    rng = np.random.default_rng(4)
    n_states, per_state = 5000, 20
    bank = DetectorBank(n_states=n_states)
    levels = 0.5 + rng.integers(0, 11, n_states).astype(float)
    for s in range(n_states):
        bank.prime(s, levels[s] + 0.1 * rng.standard_normal(20))
    states = rng.permutation(np.repeat(np.arange(n_states), per_state))
    out = bank.update_many(states, levels[states] + 0.1 * rng.standard_normal(states.size))
    assert not out.detected.any()


def test_a_detected_change_does_not_refire_and_accept_rearms():
    bank = DetectorBank()
    bank.prime(9, np.full(10, 5.5))
    readings = [bank.update(9, 0.5 + 0.01 * i) for i in range(40)]
    assert sum(r.detected for r in readings) == 1
    bank.accept(9)
    assert bank.update(9, 0.6).probability < 0.01
    back = [bank.update(9, 5.5) for _ in range(3)]
    assert [r.detected for r in back] == [False, True, False]


def test_reset_forgets_one_state_only():
    bank = DetectorBank()
    bank.prime(1, np.full(10, 5.5))
    bank.prime(2, np.full(10, 5.5))
    bank.reset(1)
    assert bank.run_length_posterior(1)[0].size == 0
    assert bank.run_length_posterior(2)[0].tolist() == [10]
    assert not any(bank.update(1, 0.5).detected for _ in range(3))


def test_bad_input_raises_config_error():
    bank = DetectorBank()
    with pytest.raises(ConfigError):
        bank.update(-1, 1.0)
    with pytest.raises(ConfigError):
        bank.update(1, float("nan"))
    with pytest.raises(ConfigError):
        bank.update_many([1, 2], [1.0])
    with pytest.raises(ConfigError):
        bank.update_many(np.array([1.5]), [1.0])
    with pytest.raises(ConfigError):
        bank.prime(3, [1.0, np.inf])


def test_custom_settings_reach_every_state():
    settings = DetectorSettings(threshold=0.9, rearm=0.1)
    bank = DetectorBank(settings)
    assert bank.settings is settings
    bank.prime(0, np.full(10, 5.5))
    assert any(bank.update(0, 0.5).detected for _ in range(3))


def test_prime_many_equals_priming_one_state_at_a_time():
    rng = np.random.default_rng(5)
    histories = {int(s): 3.5 + 0.1 * rng.standard_normal(int(n))
                 for s, n in zip(rng.choice(1000, 40, replace=False), rng.integers(0, 30, 40))}
    one, many = DetectorBank(), DetectorBank()
    for s, h in histories.items():
        one.prime(s, h)
    many.prime_many(histories)
    states = np.array(list(histories))
    xs = np.where(rng.random(states.size) < 0.5, 3.5, 7.5)
    a, b = one.update_many(states, xs), many.update_many(states, xs)
    np.testing.assert_allclose(a.probability, b.probability, rtol=1e-12, atol=1e-15)
    for s in histories:
        np.testing.assert_array_equal(one.run_length_posterior(s)[0], many.run_length_posterior(s)[0])


def test_a_new_state_that_grows_the_bank_is_read_into_the_grown_store():
    # Found by NUMBA_BOUNDSCHECK=1 after a heap corruption ("free(): invalid next size") in
    # the paper's variant on 8,000 unpooled states: `update` took the store's arrays before
    # a new state's slot grew them, so the kernel wrote past the old arrays' end.
    bank = DetectorBank(DetectorSettings())
    for state in range(1100):  # past the first capacity (1024), none primed
        bank.update(state, 2.5)
    for state in (1023, 1024, 1099):
        _, mass = bank.run_length_posterior(state)
        assert np.isclose(np.sum(mass), 1.0), (state, mass)
        assert bank.update(state, 2.5).run_length >= 0
