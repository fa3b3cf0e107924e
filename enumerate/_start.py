"""Uniform random starts: whole-configuration rejection (docs/model.md, "Uniform random start")."""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import types
from numba.extending import overload

from ._boundary import displacement, start_x
from ._jit import jit
from ._stream import next_double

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


@jit
def _draw(rng, diam, geometry, cell, height, out):
    """One attempt: place all disks independently; True if no two overlap (early exit).

    ``rng`` is a numpy Generator or a compiled stream (:func:`uniform`); ``geometry`` and
    ``cell`` are the boundary's key and numbers (``Scene.cell.kernel_key``, ``Params.cell``),
    which place a centre across the cell (:func:`._boundary.start_x`) and measure the
    displacement between two."""
    n = diam.shape[0]
    for i in range(n):
        a = 0.5 * diam[i]
        x = start_x(geometry, cell, a, uniform(rng))
        y = a + (height - 2.0 * a) * uniform(rng)
        for j in range(i):
            s = a + 0.5 * diam[j]
            dx, dy = displacement(geometry, cell, x, y, out[j, 0], out[j, 1])
            if dx * dx + dy * dy < s * s:
                return False
        out[i, 0] = x
        out[i, 1] = y
    return True


@jit
def _sample(rng, diam, geometry, cell, height, max_attempts, out):
    """Draw until an attempt succeeds; returns the attempts used, or -1 past max_attempts.

    ``geometry`` must arrive as a compile-time literal: from the batch kernel, or from Python
    through :func:`_samplers`."""
    for k in range(1, max_attempts + 1):
        if _draw(rng, diam, geometry, cell, height, out):
            return k
    return -1


@jit
def _count(rng, diam, geometry, cell, height, draws):
    out = np.empty((diam.shape[0], 2))
    accepted = 0
    for _ in range(draws):
        if _draw(rng, diam, geometry, cell, height, out):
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
    rng = trial_rng(PILOT_SEED)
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
    ``[d_i/2, width - d_i/2]``) and in ``[d_i/2, height - d_i/2]`` upwards. Whole
    configurations are drawn and rejected on any overlap (an attempt is abandoned at its first
    overlap, which draws fewer numbers but accepts exactly the same configurations), so the
    result is uniform over non-overlapping configurations, unlike re-drawing one disk.

    Parameters
    ----------
    scene : Scene
    rng : numpy.random.Generator
        The stream to draw from (see :func:`trial_rng`).

    Returns
    -------
    numpy.ndarray or None
        Positions (n, 2); ``None`` if the start hit its cap of attempts (less than 1 in 1e6).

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
