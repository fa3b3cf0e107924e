"""Estimators of what a catalog has not seen yet, interval helpers, and the two-sample
statistics of state distributions that the benchmarks use (pure functions)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["wilson_interval", "good_turing_unseen", "coverage", "chao1", "states_curve",
           "frequency_counts", "fit_exponential", "outcome_counts", "chi_square",
           "total_variation", "resample_counts", "sampling_level"]

Z95 = 1.959963984540054


def wilson_interval(count, total, z: float = Z95):
    """Wilson score interval of a binomial proportion, elementwise.

    Each pair is handed to ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``
    (about 35 us a pair). ``z`` is turned into the confidence level ``erf(z / sqrt(2))``
    (0.95 for the default, which is the exact normal quantile, not the rounded 1.96), and scipy
    takes the quantile back; the bounds match the closed form to ~1e-16, except that scipy
    returns exactly 0 at ``k = 0`` and exactly 1 at ``k = n``.

    Parameters
    ----------
    count, total : array_like of int
        Successes k and trials n, broadcast against each other; integer-valued floats are
        accepted. A pair with ``n = 0`` gives NaN bounds.
    z : float
        Two-sided normal quantile of the interval.

    Returns
    -------
    low, high : numpy.ndarray or numpy.float64
        Bounds with the broadcast shape (scalars for scalar input).

    Examples
    --------
    >>> lo, hi = wilson_interval(5, 10)
    >>> round(float(lo), 4), round(float(hi), 4)
    (0.2366, 0.7634)
    >>> wilson_interval([0, 10], 10)[1].round(4)
    array([0.2775, 1.    ])
    """
    k, n = np.broadcast_arrays(np.asarray(count), np.asarray(total))
    if not (np.array_equal(k, np.round(k)) and np.array_equal(n, np.round(n))):
        raise ValueError("wilson_interval needs whole counts and totals")
    # z (1.959963984540054 by default, the exact quantile) -> level 0.95; scipy recomputes z
    level = math.erf(z / math.sqrt(2))
    low = np.full(k.shape, math.nan)
    high = np.full(k.shape, math.nan)
    for i in np.ndindex(k.shape):
        if n[i] > 0:
            ci = stats.binomtest(int(k[i]), int(n[i])).proportion_ci(confidence_level=level,
                                                                     method="wilson")
            low[i], high[i] = ci.low, ci.high
    return low[()], high[()]


def frequency_counts(counts) -> tuple[int, int]:
    """f1 and f2: the numbers of states seen exactly once and exactly twice."""
    c = np.asarray(counts)
    return int((c == 1).sum()), int((c == 2).sum())


def good_turing_unseen(counts, trials: int) -> float:
    """Good-Turing estimate of the chance that the next trial finds a new state: f1 / trials.

    Examples
    --------
    >>> good_turing_unseen([1, 1, 2, 6], 10)
    0.2
    """
    f1, _ = frequency_counts(counts)
    return f1 / trials if trials else math.nan


def coverage(counts) -> float:
    """Sample coverage 1 - f1 / n over the MS trials n (Turing's estimate)."""
    c = np.asarray(counts)
    n = c.sum()
    return 1.0 - frequency_counts(c)[0] / n if n else math.nan


def chao1(counts) -> tuple[float, float, float]:
    """Bias-corrected Chao1 richness S + f1 (f1 - 1) / (2 (f2 + 1)) with its log-normal 95 % interval.

    A lower bound on the number of states: with probabilities spanning decades it is biased low.

    Returns
    -------
    estimate, low, high : float

    Examples
    --------
    >>> est, lo, hi = chao1([1, 1, 1, 2, 5])
    >>> est
    6.5
    """
    c = np.asarray(counts)
    s = int((c > 0).sum())
    f1, f2 = frequency_counts(c)
    extra = f1 * (f1 - 1) / (2.0 * (f2 + 1))
    est = s + extra
    if extra <= 0:
        return float(est), float(s), float(s)
    # variance of the bias-corrected form (Chao 1987 / EstimateS), log-normal interval
    var = (f1 * (f1 - 1) / (2 * (f2 + 1)) + f1 * (2 * f1 - 1) ** 2 / (4 * (f2 + 1) ** 2)
           + f1 ** 2 * f2 * (f1 - 1) ** 2 / (4 * (f2 + 1) ** 4))
    t = extra
    k = math.exp(Z95 * math.sqrt(math.log(1 + var / (t * t)))) if var > 0 else 1.0
    return float(est), float(s + t / k), float(s + t * k)


def states_curve(first_trials, trials_done: int) -> tuple[np.ndarray, np.ndarray]:
    """N_s against N_t as steps: (trial counts, states found by then)."""
    f = np.sort(np.asarray(first_trials, dtype=np.int64))
    t = np.concatenate([f + 1, [trials_done]])
    s = np.concatenate([np.arange(1, f.size + 1), [f.size]])
    return t, s


def fit_exponential(n, ns) -> tuple[float, float, float]:
    """Least-squares fit ln N_s = a N + b with ``scipy.stats.linregress``.

    Parameters
    ----------
    n, ns : array_like
        System sizes N and state counts N_s > 0.

    Returns
    -------
    a, a_stderr, b : float
        Slope, its standard error (``linregress(...).stderr``) and intercept. All NaN with
        fewer than two distinct N; the standard error is NaN with only two points (no residual
        degree of freedom, where linregress would report 0).

    Examples
    --------
    >>> a, se, b = fit_exponential([3, 4, 5, 6], [10, 30, 85, 260])
    >>> round(a, 3), round(se, 3), round(b, 3)
    (1.082, 0.01, -0.94)
    >>> fit_exponential([3, 4], [10, 30])[1]
    nan
    """
    x = np.asarray(n, dtype=float)
    y = np.log(np.asarray(ns, dtype=float))
    if x.size < 2 or np.ptp(x) == 0:
        return math.nan, math.nan, math.nan
    fit = stats.linregress(x, y)
    se = float(fit.stderr) if x.size > 2 else math.nan
    return float(fit.slope), se, float(fit.intercept)


def outcome_counts(ids) -> dict:
    """Trials per state: ``{state id: count}`` over the ids >= 0 (negative ids, the outcomes
    that are no state, are left out).

    Examples
    --------
    >>> outcome_counts([2, 0, 2, -1, 2])
    {0: 1, 2: 3}
    """
    ids = np.asarray(ids)
    keys, counts = np.unique(ids[ids >= 0], return_counts=True)
    return dict(zip(keys.tolist(), counts.tolist()))


def chi_square(ids_a, ids_b, min_expected: float = 5.0) -> tuple[float, int, float]:
    """Two-sample chi-square over outcomes, with rare outcomes pooled.

    Parameters
    ----------
    ids_a, ids_b : array_like of int
        One outcome per trial: a state id, or a negative code (not MS, unconverged), which
        counts as an outcome too.
    min_expected : float
        Outcomes whose expected count in either sample is below this are pooled into one bin
        (the chi-square approximation needs it).

    Returns
    -------
    statistic, dof, p : float, int, float
        ``(0.0, 0, 1.0)`` when fewer than two bins are left.

    Examples
    --------
    >>> stat, dof, p = chi_square([0] * 50 + [1] * 50, [0] * 70 + [1] * 30)
    >>> round(stat, 3), dof
    (8.333, 1)
    """
    ids_a, ids_b = np.asarray(ids_a), np.asarray(ids_b)
    keys = np.union1d(ids_a, ids_b)
    table = np.array([[np.sum(ids == k) for k in keys] for ids in (ids_a, ids_b)], dtype=float)
    expected = table.sum(axis=0) * table.sum(axis=1)[:, None] / table.sum()
    rare = expected.min(axis=0) < min_expected
    table = np.column_stack([table[:, ~rare], table[:, rare].sum(axis=1)]) if rare.any() else table
    table = table[:, table.sum(axis=0) > 0]
    if table.shape[1] < 2:
        return 0.0, 0, 1.0
    stat, p, dof, _ = stats.chi2_contingency(table, correction=False)
    return float(stat), int(dof), float(p)


def total_variation(a: dict, b: dict) -> float:
    """Total-variation distance ``(1/2) sum_k |P_a(k) - P_b(k)|`` between two count tables.

    Examples
    --------
    >>> total_variation({0: 3, 1: 1}, {0: 1, 2: 1})  # (3/4, 1/4, 0) against (1/2, 0, 1/2)
    0.5
    """
    keys = set(a) | set(b)
    na, nb = sum(a.values()), sum(b.values())
    return 0.5 * sum(abs(a.get(k, 0) / na - b.get(k, 0) / nb) for k in keys)


def resample_counts(rng, counts: dict) -> dict:
    """A multinomial resample of a count table: as many trials, drawn from its frequencies."""
    keys = list(counts)
    p = np.array([counts[k] for k in keys], dtype=float)
    draw = rng.multinomial(int(p.sum()), p / p.sum())
    return dict(zip(keys, draw.tolist()))


def sampling_level(rng, counts: dict, draws: int = 200) -> float:
    """The total-variation distance that sampling alone leaves between two samples of the size
    of ``counts``: the median over ``draws`` pairs of multinomial resamples of it.

    A distance between two measured distributions is read against this level: well above it,
    they differ; near it, no difference is detectable at that sample size.
    """
    return float(np.median([total_variation(resample_counts(rng, counts),
                                            resample_counts(rng, counts))
                            for _ in range(draws)]))
