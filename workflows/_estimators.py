"""Estimators of what a catalog has not seen yet, and interval helpers (pure functions)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wilson_interval", "good_turing_unseen", "coverage", "chao1", "states_curve",
           "frequency_counts", "fit_exponential"]

Z95 = 1.959963984540054


def wilson_interval(count, total, z: float = Z95):
    """Wilson score interval of a binomial proportion, elementwise.

    Examples
    --------
    >>> lo, hi = wilson_interval(5, 10)
    >>> round(float(lo), 4), round(float(hi), 4)
    (0.2366, 0.7634)
    """
    k = np.asarray(count, dtype=float)
    n = np.asarray(total, dtype=float)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return centre - half, centre + half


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
    """Least-squares fit ln N_s = a N + b; returns (a, standard error of a, b)."""
    x = np.asarray(n, dtype=float)
    y = np.log(np.asarray(ns, dtype=float))
    if x.size < 2 or np.ptp(x) == 0:
        return math.nan, math.nan, math.nan
    a, b = np.polyfit(x, y, 1)
    if x.size > 2:
        resid = y - (a * x + b)
        se = math.sqrt(resid @ resid / (x.size - 2) / ((x - x.mean()) @ (x - x.mean())))
    else:
        se = math.nan
    return float(a), float(se), float(b)
