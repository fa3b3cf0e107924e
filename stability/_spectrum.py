"""Spectral identity of states (docs/model.md, "Identity of states") and a look-up index."""

from __future__ import annotations

import bisect

import numpy as np

from mspackings.enumerate import jit
from mspackings.enumerate.compiled import jit_inline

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
    match eigenvalue by eigenvalue have sums within ``len * tol`` (and their rounding), so a
    look-up bisects to that window and compares only the few spectra inside it (not a scan of
    all states).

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
        """The lowest-numbered state whose spectrum matches, or -1 (``matches(spectrum)[0]``)."""
        lam = np.sort(_as_spectrum(spectrum))
        if lam.size not in self._buckets:
            return -1
        return int(_first_matches(*self._lookup_arrays(lam.size), lam[None], self.tol)[0])

    def find_batch(self, spectra) -> np.ndarray:
        """:meth:`find` of each row of a ``(B, m)`` array of NaN-padded spectra, in one compiled
        call per spectrum length: each row's window in the bucket's arrays, then the few states
        added since those were built.

        Examples
        --------
        >>> index = SpectrumIndex()
        >>> index.add([0.5, 1.0]), index.add([0.7, 1.0, 2.0])
        (0, 1)
        >>> index.find_batch([[0.7, 1.0, 2.0], [0.5, 1.0, np.nan], [0.6, 1.0, np.nan]]).tolist()
        [1, 0, -1]
        """
        spectra = np.asarray(spectra, dtype=np.float64)
        if spectra.ndim != 2:
            raise ValueError(f"spectra must be a 2-d array (one spectrum a row), got shape "
                             f"{spectra.shape}")
        found = np.full(spectra.shape[0], -1, dtype=np.int64)
        lengths = np.count_nonzero(~np.isnan(spectra), axis=1)
        for size in np.unique(lengths).tolist():
            if size not in self._buckets:
                continue
            rows = np.flatnonzero(lengths == size)
            # NaN sorts last; contiguous, so that every length calls one compiled signature
            lams = np.ascontiguousarray(np.sort(spectra[rows], axis=1)[:, :size])
            found[rows] = _first_matches(*self._lookup_arrays(size), lams, self.tol)
        return found

    def _lookup_arrays(self, size):
        """(sums, ids, spectra) of a bucket sorted by sum, and (ids, spectra) of the states added
        to it since: rebuilt once they lag by a quarter, so growth stays amortised linear."""
        keys, ids = self._buckets[size]
        recent = self._recent.setdefault(size, [])
        arrays = self._arrays.get(size)
        if arrays is None or len(recent) > max(32, arrays[1].size // 4):
            recent.clear()
            arrays = (np.array(keys), np.array(ids, dtype=np.int64),
                      np.array([self._spectra[i] for i in ids]).reshape(len(ids), size),
                      np.empty(0, dtype=np.int64), np.empty((0, size)))
        elif arrays[3].size != len(recent):
            arrays = arrays[:3] + (np.array(recent, dtype=np.int64),
                                   np.array([self._spectra[i] for i in recent]).reshape(
                                       len(recent), size))
        self._arrays[size] = arrays
        return arrays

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
        width = _half_width(key, lam.size, self.tol)
        lo = bisect.bisect_left(keys, key - width)
        hi = bisect.bisect_right(keys, key + width)
        return sorted(state for state in ids[lo:hi]
                      if np.all(np.abs(self._spectra[state] - lam) < self.tol))


@jit
def _half_width(total, n, tol):
    """How far apart the sums of two matching spectra of ``n`` eigenvalues may lie: under
    ``n tol``, widened by the rounding of the two sums (summed in different orders) so that
    the window never loses a match; the rows inside it are compared eigenvalue by eigenvalue."""
    width = n * tol
    return width + 4.0 * n * 2.220446049250313e-16 * (abs(total) + width)


@jit
def _first_match(keys, ids, spectra, lam, tol):
    """The lowest id among ``spectra`` rows (sorted by their sums ``keys``) within ``tol`` of
    ``lam`` eigenvalue by eigenvalue, or -1: only the rows whose sum lies within
    ``len * tol`` of ``lam``'s can match."""
    total = 0.0
    for x in lam:
        total += x
    width = _half_width(total, lam.shape[0], tol)
    lo = _bisect(keys, total - width, False)
    hi = _bisect(keys, total + width, True)
    best = -1
    for row in range(lo, hi):
        if best >= 0 and ids[row] > best:
            continue
        if _within(spectra[row], lam, tol):
            best = ids[row]
    return best


@jit_inline
def _bisect(keys, x, right):
    """``np.searchsorted(keys, x, side="right" if right else "left")`` for sorted ``keys``
    without NaN (a NaN ``x`` sorts last, as in numpy); numba's searchsorted costs seconds to
    compile, which the client pays when the first batch arrives."""
    lo = 0
    hi = keys.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if (not keys[mid] > x) if right else (not keys[mid] >= x):
            lo = mid + 1
        else:
            hi = mid
    return lo


@jit
def _within(a, b, tol):
    """Every |a_k - b_k| < tol (False where one is NaN)."""
    for k in range(b.shape[0]):
        if not abs(a[k] - b[k]) < tol:
            return False
    return True


@jit
def _first_matches(keys, ids, spectra, recent_ids, recent, lams, tol):
    """The lowest matching state of each row of ``lams`` (sorted spectra of one length): its
    window among the sorted ``spectra``, else the first of the ``recent`` ones (all numbered
    higher, in order) within ``tol`` eigenvalue by eigenvalue; -1 if none."""
    found = np.empty(lams.shape[0], dtype=np.int64)
    for r in range(lams.shape[0]):
        lam = lams[r]
        best = _first_match(keys, ids, spectra, lam, tol)
        for j in range(recent.shape[0]):
            if best >= 0:
                break
            if _within(recent[j], lam, tol):
                best = recent_ids[j]
        found[r] = best
    return found
