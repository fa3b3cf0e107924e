"""Spectral identity of states (docs/model.md, "Identity of states") and a look-up index."""

from __future__ import annotations

import bisect

import numpy as np

from mspackings.enumerate import jit

__all__ = ["same_spectrum", "SpectrumIndex", "SPECTRUM_TOLERANCE"]

#: Absolute tolerance on each sorted eigenvalue, eps / (m_s sigma_s^2); independent of gamma.
SPECTRUM_TOLERANCE = 1e-6


def _as_spectrum(values) -> np.ndarray:
    lam = np.asarray(values, dtype=np.float64)
    if lam.ndim != 1:
        raise ValueError(f"a spectrum must be a 1-d array of eigenvalues, got shape {lam.shape}")
    return lam[~np.isnan(lam)]


def same_spectrum(a, b, tol: float = SPECTRUM_TOLERANCE) -> bool:
    """Whether two spectra are one state: equal length (N') and every sorted eigenvalue within tol.

    NaN padding (as stored) is ignored.

    Examples
    --------
    >>> same_spectrum([0.1, 2.0], [0.1 + 5e-7, 2.0])
    True
    >>> same_spectrum([0.1, 2.0], [0.1, 2.0, 3.0])
    False
    """
    a, b = np.sort(_as_spectrum(a)), np.sort(_as_spectrum(b))
    return a.shape == b.shape and bool(np.all(np.abs(a - b) < tol))


class SpectrumIndex:
    """In-memory index of state spectra; finds the lowest-numbered matching state.

    States are bucketed by length and sorted by the sum of their eigenvalues: two spectra that
    match eigenvalue by eigenvalue have sums within ``len * tol``, so a look-up bisects to that
    window and compares only the few spectra inside it (not a scan of all states).

    Parameters
    ----------
    tol : float
        Absolute tolerance per eigenvalue.

    Examples
    --------
    >>> index = SpectrumIndex()
    >>> index.add([0.5, 1.0])
    0
    >>> index.add([0.7, 1.0])
    1
    >>> index.find([0.7 + 1e-8, 1.0]), index.find([0.6, 1.0])
    (1, -1)
    >>> index.add([0.7, 1.0 + 1e-7])
    2
    >>> index.matches([0.7, 1.0])
    [1, 2]
    """

    def __init__(self, tol: float = SPECTRUM_TOLERANCE):
        self.tol = float(tol)
        self._buckets: dict[int, tuple[list, list]] = {}
        self._spectra: list[np.ndarray] = []
        # a bucket as arrays for find, rebuilt only once it lags by a quarter (amortised), and
        # the states added to it since, looked at on a miss (their numbers are the highest)
        self._arrays: dict[int, tuple] = {}
        self._recent: dict[int, list[int]] = {}

    def __len__(self) -> int:
        return len(self._spectra)

    def add(self, spectrum) -> int:
        """Add a state's first spectrum; returns its state number (0, 1, ...)."""
        lam = np.sort(_as_spectrum(spectrum))
        keys, ids = self._buckets.setdefault(lam.size, ([], []))
        key = float(lam.sum())
        at = bisect.bisect_right(keys, key)
        keys.insert(at, key)
        state = len(self._spectra)
        ids.insert(at, state)
        self._spectra.append(lam)
        self._recent.setdefault(lam.size, []).append(state)
        return state

    def find(self, spectrum) -> int:
        """The lowest-numbered state whose spectrum matches, or -1 (``matches(spectrum)[0]``:
        a compiled scan of the bucket's window, then the few states added since its arrays were
        built)."""
        lam = np.sort(_as_spectrum(spectrum))
        bucket = self._buckets.get(lam.size)
        if bucket is None:
            return -1
        arrays = self._arrays.get(lam.size)
        recent = self._recent.setdefault(lam.size, [])
        built = 0 if arrays is None else arrays[1].size
        if len(recent) > max(32, built // 4):
            keys, ids = bucket
            arrays = (np.array(keys), np.array(ids, dtype=np.int64),
                      np.array([self._spectra[i] for i in ids]).reshape(len(ids), lam.size))
            self._arrays[lam.size] = arrays
            recent.clear()
        found = -1 if arrays is None else int(_first_match(*arrays, lam, self.tol))
        if found >= 0:
            return found  # a state added since the arrays were built has a higher number
        for state in recent:
            if np.all(np.abs(self._spectra[state] - lam) < self.tol):
                return state
        return -1

    def matches(self, spectrum) -> list[int]:
        """Every state whose spectrum matches, lowest-numbered first.

        A packing and its mirror image have one spectrum, so a caller that keeps mirror images
        apart tells the matches apart by another view (Delta R without the mirror).
        """
        lam = np.sort(_as_spectrum(spectrum))
        bucket = self._buckets.get(lam.size)
        if bucket is None:
            return []
        keys, ids = bucket
        key = float(lam.sum())
        width = lam.size * self.tol
        lo = bisect.bisect_left(keys, key - width)
        hi = bisect.bisect_right(keys, key + width)
        return sorted(state for state in ids[lo:hi]
                      if np.all(np.abs(self._spectra[state] - lam) < self.tol))


@jit
def _first_match(keys, ids, spectra, lam, tol):
    """The lowest id among ``spectra`` rows (sorted by their sums ``keys``) within ``tol`` of
    ``lam`` eigenvalue by eigenvalue, or -1: only the rows whose sum lies within
    ``len * tol`` of ``lam``'s can match."""
    total = 0.0
    for x in lam:
        total += x
    width = lam.shape[0] * tol
    lo = np.searchsorted(keys, total - width, side="left")
    hi = np.searchsorted(keys, total + width, side="right")
    best = -1
    for row in range(lo, hi):
        if best >= 0 and ids[row] > best:
            continue
        same = True
        for k in range(lam.shape[0]):
            if not abs(spectra[row, k] - lam[k]) < tol:
                same = False
                break
        if same:
            best = ids[row]
    return best
