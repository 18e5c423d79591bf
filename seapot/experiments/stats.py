"""Means with 95% confidence intervals for per-run measurements, and paired comparisons of methods.

Intervals for a mean use Student's t over the runs; a difference between two methods uses
the per-run differences (the runs share seeds, so they are paired); a ratio of two means
uses a percentile bootstrap over runs with a fixed generator, so the same results always give
the same interval.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as _st


def mean_ci(x: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """{"mean", "low", "high", "n"} of the mean of `x` (one value per run)."""
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    m = float(x.mean()) if n else float("nan")
    if n < 2:
        return {"mean": m, "low": m, "high": m, "n": int(n)}
    half = float(_st.t.ppf(0.5 + level / 2, n - 1) * x.std(ddof=1) / np.sqrt(n))
    return {"mean": m, "low": m - half, "high": m + half, "n": int(n)}


def paired_diff_ci(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """The mean of a - b over paired runs, with its interval."""
    return mean_ci(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), level)


def ratio_ci(num: np.ndarray, den: np.ndarray, level: float = 0.95, resamples: int = 4000,
             seed: int = 0) -> dict[str, float]:
    """mean(num) / mean(den), with a paired percentile-bootstrap interval over runs."""
    num, den = np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)
    r = float(num.mean() / den.mean())
    if num.size < 2:
        return {"mean": r, "low": r, "high": r, "n": int(num.size)}
    rng = np.random.default_rng(seed)
    idx = rng.integers(num.size, size=(resamples, num.size))
    with np.errstate(divide="ignore", invalid="ignore"):
        boot = num[idx].mean(axis=1) / den[idx].mean(axis=1)
    lo, hi = np.nanpercentile(boot, [50 * (1 - level), 50 * (1 + level)])
    return {"mean": r, "low": float(lo), "high": float(hi), "n": int(num.size)}


def paired(a: np.ndarray, b: np.ndarray, level: float = 0.95, resamples: int = 4000,
           seed: int = 0) -> dict[str, float]:
    """How `a` compares with `b` run by run (the runs share seeds, so they are paired).

    The runs of a heavy-tailed baseline (one R-MAX run at -8,964 among runs near -300) make a
    Student-t interval of the mean difference wide and symmetric where the runs agree; so the
    verdicts read a sign test over the runs (two-sided, ties dropped) and a percentile-bootstrap
    interval of the mean difference, resampled over runs with a fixed generator (the same
    results always give the same interval). The median difference and the worst run's stand
    beside the mean.

    Returns {"mean", "low", "high", "median", "worst", "wins", "losses", "ties", "p", "n"}:
    wins are runs where a > b.
    """
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    n = int(d.size)
    if n == 0:
        nan = float("nan")
        return {"mean": nan, "low": nan, "high": nan, "median": nan, "worst": nan, "wins": 0, "losses": 0,
                "ties": 0, "p": 1.0, "n": 0}
    m = float(d.mean())
    lo = hi = m
    if n > 1:
        rng = np.random.default_rng(seed)
        boot = d[rng.integers(n, size=(resamples, n))].mean(axis=1)
        lo, hi = (float(v) for v in np.percentile(boot, [50 * (1 - level), 50 * (1 + level)]))
    wins, losses = int((d > 0).sum()), int((d < 0).sum())
    p = float(_st.binomtest(wins, wins + losses, 0.5).pvalue) if wins + losses else 1.0
    return {"mean": m, "low": lo, "high": hi, "median": float(np.median(d)), "worst": float(d.min()),
            "wins": wins, "losses": losses, "ties": n - wins - losses, "p": p, "n": n}


def ahead(c: dict[str, float], alpha: float = 0.05) -> bool:
    """`a` is ahead of `b`: the sign test rejects a tie and the bootstrap interval is above 0."""
    return c["wins"] > c["losses"] and c["p"] < alpha and c["low"] > 0


def behind(c: dict[str, float], alpha: float = 0.05) -> bool:
    """`a` is behind `b`: the mirror of `ahead`."""
    return c["losses"] > c["wins"] and c["p"] < alpha and c["high"] < 0


def spread(x: np.ndarray) -> dict[str, float]:
    """The mean with its interval, and the median and the worst run beside it."""
    x = np.asarray(x, dtype=np.float64)
    out = mean_ci(x)
    out["median"] = float(np.median(x)) if x.size else float("nan")
    out["worst"] = float(x.min()) if x.size else float("nan")
    return out


def verdict_text(c: dict[str, float], unit: str = "") -> str:
    """A paired comparison in words: mean [interval], median, runs ahead, p."""
    return (f"{c['mean']:+.1f}{unit} [{c['low']:+.1f}, {c['high']:+.1f}], median {c['median']:+.1f}, "
            f"ahead in {c['wins']} of {c['n']} runs (behind in {c['losses']}; sign test p = {c['p']:.2g})")
