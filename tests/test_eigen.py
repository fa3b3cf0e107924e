"""The compiled symmetric eigensolver against LAPACK and against its own definition.

A backward-stable solver returns the exact eigenpairs of ``A + E`` with ``||E|| <= p(n) eps
||A||`` (LAPACK Users' Guide, *Error bounds for the symmetric eigenproblem*: ``p(n)`` a modestly
growing function of n). Householder tridiagonalisation applies n - 2 reflections and QL about
n rotations a sweep over a few sweeps, each a few eps: ``p(n) = 2 n``. Two such solvers (this one
and LAPACK's) then agree within ``2 p(n) eps ||A||``, and ``A v - lambda v`` and ``V^T V - I``
are of that order.
"""

import numpy as np
import pytest

from mspackings.enumerate import symmetric_eigen, symmetric_eigenvalues

EPS = np.finfo(float).eps
#: ``2 p(n) / n`` of the module's docstring.
BACKWARD_CONSTANT = 4.0


def _matrices(rng):
    for n in (1, 2, 3, 7, 14, 30, 60):
        a = rng.normal(size=(n, n))
        yield "random", a + a.T
        q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        lam = np.round(rng.normal(size=n))  # repeated eigenvalues, zeros among them
        b = (q * lam) @ q.T
        yield "degenerate", 0.5 * (b + b.T)
    yield "diagonal", np.diag([3.0, -1.0, 2.0, 2.0])
    yield "zero", np.zeros((5, 5))
    yield "graded", np.diag(10.0 ** np.arange(-8, 4)) + 1e-9  # a stiff D: 1e-8 to 1e3


@pytest.mark.parametrize("case", range(17))
def test_eigenpairs_are_those_of_a_backward_stable_solver(case):
    kind, a = list(_matrices(np.random.default_rng(5)))[case]
    n = a.shape[0]
    lam, vec = symmetric_eigen(a)
    scale = max(np.abs(np.linalg.eigvalsh(a)).max(), np.finfo(float).tiny)
    bound = BACKWARD_CONSTANT * n * EPS * scale
    np.testing.assert_array_less(np.abs(lam - np.linalg.eigvalsh(a)), bound + 1e-300)
    assert np.all(np.diff(lam) >= 0.0)
    np.testing.assert_array_less(np.abs(a @ vec - vec * lam), bound + 1e-300)
    np.testing.assert_array_less(np.abs(vec.T @ vec - np.eye(n)), BACKWARD_CONSTANT * n * EPS)
    np.testing.assert_array_equal(symmetric_eigenvalues(a), lam)


def test_only_the_lower_triangle_is_read_and_the_input_is_kept():
    rng = np.random.default_rng(8)
    a = rng.normal(size=(9, 9))
    a = a + a.T
    junk = a.copy()
    junk[np.triu_indices(9, 1)] = 1e300
    kept = junk.copy()
    lam, vec = symmetric_eigen(junk)
    np.testing.assert_array_equal(junk, kept)
    ref_lam, ref_vec = symmetric_eigen(a)
    np.testing.assert_array_equal(lam, ref_lam)
    np.testing.assert_array_equal(vec, ref_vec)


def test_empty_and_non_finite_matrices_return_without_hanging():
    lam, vec = symmetric_eigen(np.zeros((0, 0)))
    assert lam.shape == (0,) and vec.shape == (0, 0)
    lam, _ = symmetric_eigen(np.full((4, 4), np.nan))
    assert lam.shape == (4,)
