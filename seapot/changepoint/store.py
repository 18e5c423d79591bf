"""Storage of run-length posteriors for many states, in the layout the numba kernels read.

The single detector and the bank differ only in how they name states; both keep their
posteriors here, so priming from a source history, resetting and accepting a new regime
are written once. Slots are handed out on demand and the arrays grow by doubling, so
memory follows the number of states actually seen.
"""

from __future__ import annotations

import numpy as np

from seapot.changepoint import _kernels as k
from seapot.changepoint.defaults import DetectorSettings
from seapot.changepoint.hazard import hazard_table


class RunLengthStore:
    """Run-length posteriors of ``size`` slots, ``32 * run_cap + 24`` bytes each.

    Attributes:
        settings: The detector settings every slot shares.
        cfg: Scalar settings packed for the kernels.
        table: Per-count constants (``kappa``, ``alpha``, Student-t constants, hazard).
        post: ``(capacity, run_cap, 4)`` float array; see `seapot.changepoint._kernels`.
        meta: ``(capacity, 3)`` int array; see `seapot.changepoint._kernels`.
        size: Number of slots in use.
    """

    def __init__(self, settings: DetectorSettings, capacity: int = 1) -> None:
        prior = settings.prior
        self.settings = settings
        self.cfg = k.config_vector(prior.mu0, prior.kappa, prior.alpha, prior.beta,
                                   settings.threshold, settings.rearm, settings.prune)
        self.table = k.count_table(self.cfg, hazard_table(settings.hazard, settings.run_cap))
        capacity = max(1, int(capacity))
        self.post = np.zeros((capacity, settings.run_cap, 4))
        self.meta = np.zeros((capacity, 3), dtype=np.int64)
        self.size = 0

    def take(self) -> int:
        """One more slot, its rows left as they are: for a caller that writes both next."""
        if self.size == self.post.shape[0]:
            capacity = 2 * self.post.shape[0]
            self.post = _grown(self.post, capacity)
            self.meta = _grown(self.meta, capacity)
        self.size += 1
        return self.size - 1

    def allocate(self, count: int) -> np.ndarray:
        """Hand out ``count`` fresh slots (no readings yet, armed).

        Args:
            count: How many slots.

        Returns:
            The new slot indices.
        """
        need = self.size + count
        if need > self.post.shape[0]:
            capacity = max(need, 2 * self.post.shape[0])
            self.post = _grown(self.post, capacity)
            self.meta = _grown(self.meta, capacity)
        slots = np.arange(self.size, need)
        self.size = need
        self.reset(slots)
        return slots

    def reset(self, slots: np.ndarray | int) -> None:
        """Forget everything the slots have seen; the next reading starts afresh."""
        self.post[slots] = 0.0
        self.meta[slots] = 0
        self.meta[slots, k.ARMED] = 1

    def prime(self, slot: int, history: np.ndarray) -> None:
        """Make ``history`` one regime: the slot's posterior is a single run over it.

        Args:
            slot: The slot.
            history: Earlier readings (for example the source task's), taken as one regime.
        """
        history = np.asarray(history, dtype=float).ravel()
        mean = history.mean() if history.size else 0.0
        sq_dev = ((history - mean) ** 2).sum()
        self.prime_summary(np.array([slot]), np.array([history.size]), np.array([mean]),
                           np.array([sq_dev]))

    def prime_summary(self, slots: np.ndarray, counts: np.ndarray, means: np.ndarray,
                      sq_devs: np.ndarray) -> None:
        """`prime` many slots at once from each history's count, mean and sum of squared deviations.

        Args:
            slots: The slots.
            counts: Readings in each history (0: the slot starts empty).
            means: Mean of each history.
            sq_devs: Sum of squared deviations from the mean of each history.
        """
        p = self.settings.prior
        self.reset(slots)
        some = counts > 0
        slots, n, mean, sq_dev = slots[some], counts[some], means[some], sq_devs[some]
        kappa = p.kappa + n
        beta = p.beta + 0.5 * sq_dev + p.kappa * n * (mean - p.mu0) ** 2 / (2.0 * kappa)
        self._set_single_run(slots, n, (p.kappa * p.mu0 + n * mean) / kappa, beta)
    def accept(self, slot: int) -> None:
        """Take the slot's likeliest run as its regime from now on, and re-arm it.

        The run becomes the detector's starting run, so it no longer counts as a change.
        """
        weights = self.post[slot, :, k.WEIGHT]
        if self.meta[slot, k.N_OBS] == 0:
            return
        best = int(np.argmax(weights))
        count = self._count(slot, best)
        self._set_single_run(np.array([slot]), np.array([count]),
                             self.post[slot, [best], k.MU], self.post[slot, [best], k.BETA])

    def run_length_posterior(self, slot: int) -> tuple[np.ndarray, np.ndarray]:
        """The slot's posterior over run lengths.

        Returns:
            ``(run_lengths, probabilities)`` over the live bins; the last bin stands for
            its own count "or longer" once runs reach the cap.
        """
        weights = self.post[slot, :, k.WEIGHT]
        live = np.flatnonzero(weights > 0.0)
        runs = np.array([self._count(slot, i) for i in live], dtype=np.int64)
        return runs, weights[live].copy()

    def nbytes(self) -> int:
        """Bytes used by the slots in use."""
        per_slot = self.post[0].nbytes + self.meta[0].nbytes
        return per_slot * self.size

    def _count(self, slot: int, i: int) -> int:
        bins = self.settings.run_cap
        return i + 1 if i < bins - 1 else int(self.meta[slot, k.CAP_COUNT])

    def _set_single_run(self, slots: np.ndarray, counts: np.ndarray, mu: np.ndarray,
                        beta: np.ndarray) -> None:
        """Each slot holds one run of ``counts`` readings with posterior ``mu``, ``beta``."""
        bins = self.settings.run_cap
        i = np.minimum(counts, bins) - 1
        self.post[slots] = 0.0
        self.post[slots, i, k.MU] = mu
        self.post[slots, i, k.BETA] = beta
        self.post[slots, i, k.LOG_BETA] = np.log(beta)
        self.post[slots, i, k.WEIGHT] = 1.0
        self.meta[slots, k.CAP_COUNT] = np.where(i == bins - 1, counts, 0)
        self.meta[slots, k.N_OBS] = counts
        self.meta[slots, k.ARMED] = 1


def _grown(array: np.ndarray, capacity: int) -> np.ndarray:
    out = np.zeros((capacity,) + array.shape[1:], dtype=array.dtype)
    out[: array.shape[0]] = array
    return out
