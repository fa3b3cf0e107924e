"""Uniform random starts: the distribution of whole-configuration rejection, drawn by two-block
rejection (docs/model.md, "Uniform random start")."""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import types
from numba.extending import overload

from ._boundary import displacement, start_x
from ._jit import jit, jit_inline
from ._stream import next_double, stream_of

__all__ = ["random_start", "acceptance_rate", "StartError", "trial_rng"]

#: Pilot: seed, chunk of draws, draws at most, acceptances that end it early.
PILOT_SEED = 20091215
PILOT_CHUNK = 200_000
PILOT_MAX_DRAWS = 20_000_000
PILOT_TARGET_ACCEPTED = 400
#: Scenes whose acceptance rate is below this are refused.
MIN_ACCEPTANCE = 1e-6
#: Cap on draws for one start, as a multiple of the expected number 1/p_low, where p_low is a
#: lower bound on the rate. (1 - p)^(14/p) < exp(-14) < 1e-6: a start fails less than 1 in 1e6.
CAP_MULTIPLE = 14.0


class StartError(ValueError):
    """A scene whose random start cannot be drawn at a workable rate."""


def uniform(source):
    """The next uniform double of ``source``: a numpy Generator or a compiled stream
    (:mod:`._stream`, the same numbers); compiled code only."""
    raise NotImplementedError("uniform is compiled only")


@overload(uniform)
def _uniform(source):
    if isinstance(source, types.Array):
        return lambda source: next_double(source)
    return lambda source: source.random()


@jit_inline
def _draw(rng, diam, order, lo, hi, geometry, cell, height, pos):
    """One attempt at disks ``order[lo:hi]``, into rows ``lo:hi`` of ``pos``: each placed
    independently, abandoned at the first overlap. Returns the disks placed, negated when the
    attempt failed.

    ``rng`` is a numpy Generator or a compiled stream (:func:`uniform`); ``geometry`` and
    ``cell`` are the boundary's key and numbers (``Scene.cell.kernel_key``, ``Params.cell``),
    which place a centre across the cell (:func:`._boundary.start_x`) and measure the
    displacement between two."""
    placed = 0
    for i in range(lo, hi):
        a = 0.5 * diam[order[i]]
        x = start_x(geometry, cell, a, uniform(rng))
        y = a + (height - 2.0 * a) * uniform(rng)
        placed += 1
        for j in range(lo, i):
            s = a + 0.5 * diam[order[j]]
            dx, dy = displacement(geometry, cell, x, y, pos[j, 0], pos[j, 1])
            if dx * dx + dy * dy < s * s:
                return -placed
        pos[i, 0] = x
        pos[i, 1] = y
    return placed


@jit_inline
def _draw_block(rng, diam, order, lo, hi, geometry, cell, height, budget, pos):
    """Disks ``order[lo:hi]`` placed by whole-block rejection (:func:`_draw` until an attempt
    succeeds) into rows ``lo:hi`` of ``pos``: uniform over the block's non-overlapping
    configurations. Returns the disks placed, or -1 once more than ``budget`` were."""
    placed = 0
    while True:
        got = _draw(rng, diam, order, lo, hi, geometry, cell, height, pos)
        placed += abs(got)
        if got >= 0:
            return placed
        if placed > budget:
            return -1


@jit_inline
def _largest_first(diam):
    """Indices of ``diam`` from the largest to the smallest, ties in index order: the order of
    ``np.argsort(-diam, kind="mergesort")`` (a stable sort), by insertion (N is small, and
    numba's merge sort costs seconds to compile)."""
    n = diam.shape[0]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = i
        while k > 0 and diam[order[k - 1]] < diam[i]:
            order[k] = order[k - 1]
            k -= 1
        order[k] = i
    return order


@jit
def _sample(rng, diam, geometry, cell, height, max_attempts, out):
    """A uniform start by two-block rejection; returns the block pairs drawn, or -1 past the cap.

    The disks, largest first, are split into two halves A and B. Each half is drawn by
    whole-block rejection (:func:`_draw_block`), which makes it uniform over its own
    non-overlapping configurations, independently of the other; the pair is kept if no disk of
    A overlaps one of B, and otherwise both halves are drawn anew. The pair's density is
    constant wherever all N disks are apart, so the kept pair is uniform over non-overlapping
    configurations of all N: exactly the distribution of whole-configuration rejection
    (which ``tests/test_starts.py`` compares it with). It places about 2.4 times
    fewer disks at N = 7, since a failure between the halves no longer throws away the work of
    rejecting within them over and over. The cap is ``n * max_attempts`` disks placed, the most
    whole-configuration rejection could place in ``max_attempts`` attempts. ``geometry`` must
    arrive as a compile-time literal: from the batch kernel, or from Python through
    :func:`_samplers`."""
    n = diam.shape[0]
    order = _largest_first(diam)
    pos = np.empty((n, 2))
    half = n // 2
    budget = n * max_attempts
    pairs = 0
    while True:
        pairs += 1
        placed = _draw_block(rng, diam, order, 0, half, geometry, cell, height, budget, pos)
        if placed < 0:
            return -1
        budget -= placed
        placed = _draw_block(rng, diam, order, half, n, geometry, cell, height, budget, pos)
        if placed < 0:
            return -1
        budget -= placed
        apart = True
        for i in range(half, n):
            a = 0.5 * diam[order[i]]
            for j in range(half):
                s = a + 0.5 * diam[order[j]]
                dx, dy = displacement(geometry, cell, pos[i, 0], pos[i, 1], pos[j, 0], pos[j, 1])
                if dx * dx + dy * dy < s * s:
                    apart = False
                    break
            if not apart:
                break
        if apart:
            for k in range(n):
                out[order[k], 0] = pos[k, 0]
                out[order[k], 1] = pos[k, 1]
            return pairs
        if budget < 0:
            return -1


@jit
def _count(rng, diam, geometry, cell, height, draws):
    """Whole-configuration attempts (the disks in their order) that succeed, of ``draws``."""
    n = diam.shape[0]
    out = np.empty((n, 2))
    order = np.arange(n)
    accepted = 0
    for _ in range(draws):
        if _draw(rng, diam, order, 0, n, geometry, cell, height, out) >= 0:
            accepted += 1
    return accepted


@functools.cache
def _samplers(geometry: int):
    """:func:`_sample` and :func:`_count` for Python callers, with the boundary's key frozen in
    as a compile-time literal (as the kernels' closures do; see :func:`._kernels.kernels`)."""
    key = int(geometry)

    @jit
    def sample(rng, diam, cell, height, max_attempts, out):
        return _sample(rng, diam, key, cell, height, max_attempts, out)

    @jit
    def count(rng, diam, cell, height, draws):
        return _count(rng, diam, key, cell, height, draws)

    return sample, count


def trial_rng(seed: int, *key: int) -> np.random.Generator:
    """The random stream of trial ``key`` of a campaign with ``seed``, derived from them alone."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=key)))


@functools.lru_cache(maxsize=256)
def _pilot(diam_key: tuple, geometry: int, cell: tuple, height: float) -> tuple[int, int]:
    diam = np.array(diam_key)
    rng = stream_of(trial_rng(PILOT_SEED))  # the numbers of the Generator, drawn as the batch draws
    accepted = draws = 0
    while draws < PILOT_MAX_DRAWS and accepted < PILOT_TARGET_ACCEPTED:
        accepted += _samplers(geometry)[1](rng, diam, cell, height, PILOT_CHUNK)
        draws += PILOT_CHUNK
        if draws >= 2_000_000 and accepted == 0:
            break  # already below 1.5e-6 at 95 %; no need to go on
    return accepted, draws


def acceptance_rate(scene) -> tuple[float, int]:
    """Estimated acceptance rate of whole-configuration rejection, from a seeded pilot.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    rate : float
        Accepted over drawn configurations.
    max_attempts : int
        The cap on attempts for one start (``CAP_MULTIPLE`` over a lower bound on the rate).
    """
    accepted, draws = _pilot(tuple(scene.diameters), scene.cell.kernel_key, scene.cell.params,
                             scene.height)
    rate = accepted / draws
    if rate < MIN_ACCEPTANCE:
        raise StartError(
            f"height: the random start of this scene is accepted at a rate of {rate:.2g} "
            f"(< {MIN_ACCEPTANCE:g}); a height of {_workable_height(scene):.4g} or more gives a "
            f"workable rate")
    low = rate * max(0.5, 1.0 - 3.0 / math.sqrt(accepted))
    return rate, int(math.ceil(CAP_MULTIPLE / low))


def _workable_height(scene) -> float:
    height = scene.height
    diam = tuple(scene.diameters)
    for _ in range(60):
        height *= 1.25
        accepted, draws = _pilot(diam, scene.cell.kernel_key, scene.cell.params, height)
        if accepted / draws >= 1e-3:
            break
    return height


def random_start(scene, rng: np.random.Generator) -> np.ndarray | None:
    """A start drawn uniformly over non-overlapping configurations in the start box.

    Every disk's centre lies across the cell as its boundary places it (in the walled cell
    ``[d_i/2, width - d_i/2]``) and in ``[d_i/2, height - d_i/2]`` upwards. The result is
    uniform over non-overlapping configurations, the distribution of whole-configuration
    rejection, unlike re-drawing one disk: two halves of the disks are each drawn by
    whole-block rejection and kept together only if they do not overlap (:func:`_sample`).

    Parameters
    ----------
    scene : Scene
    rng : numpy.random.Generator
        The stream to draw from (see :func:`trial_rng`).

    Returns
    -------
    numpy.ndarray or None
        Positions (n, 2); ``None`` if the start hit its cap (less than 1 in 1e6).

    Raises
    ------
    StartError
        If the scene's acceptance rate is below ``MIN_ACCEPTANCE``; the message names a height
        with a workable rate.
    """
    _, cap = acceptance_rate(scene)
    out = np.empty((scene.n, 2))
    sample = _samplers(scene.cell.kernel_key)[0]
    used = sample(rng, scene.diameters, scene.cell.params, scene.height, cap, out)
    return out if used > 0 else None
