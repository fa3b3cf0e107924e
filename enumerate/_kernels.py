"""The compiled kernels of one scene structure, as a bundle: the one place where the force
field (:mod:`._forcefield`), the Newton finish (:mod:`._finish`) and the integrator
(:mod:`._integrator`) are specialised on a structure; :func:`precompile` compiles the batch
kernel's costly parts on their own, typed as the batch calls them.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numba
import numpy as np

from ._finish import _basin, _heads_to, _newton, _offsets, _settles
from ._forcefield import (_conservative_forces, _contact_list, _forces, _hessian, _overlaps,
                          _potential_energy)
from ._integrator import _advance, _deposit, _integrate, _mechanical_energy, _vibrate
from ._jit import jit
from ._start import _sample, acceptance_rate
from ._stream import stream_for

#: The batch kernel's costly parts that :func:`precompile` compiles on their own, so that a
#: machine's first run can compile them on different workers at once: the Newton finish, the
#: basin test of its point, a trial's start (the random stream and the sampler) and the
#: dynamics between Newton tries (the Verlet steps, the energies and the settling test).
BATCH_PARTS = ("newton", "basin", "start", "dynamics")


@functools.cache
def kernels(geometry: int, walls: bool, gravity: bool, damping: bool) -> SimpleNamespace:
    """The kernels of one boundary and scene structure (compiled lazily, cached on disk).

    ``geometry`` is the boundary's key (``Scene.cell.kernel_key``, :func:`._boundary.register`),
    the flags say whether walls, gravity and damping are present. All four are closure
    constants, so the implementations are compiled with them as literals: the boundary's
    compiled geometry is chosen by the key and dead branches are removed. The closures hold
    nothing else, and a signature holds no class of the boundary's module, so the on-disk cache
    stays valid across processes, with or without that module.
    """
    K, W, G, D = int(geometry), bool(walls), bool(gravity), bool(damping)

    @jit
    def forces(pos, vel, p, fc, ft):
        return _forces(pos, vel, p, fc, ft, 0.0, 0.0, K, W, G, D)

    @jit
    def conservative_forces(pos, p, fc):
        return _conservative_forces(pos, p, fc, K, W, G, D)

    @jit
    def potential_energy(pos, p):
        return _potential_energy(pos, p, 0.0, K, W, G, D)

    @jit
    def hessian(pos, p, min_force, keep, out):
        return _hessian(pos, p, min_force, keep, out, K, W, G, D)

    @jit
    def overlaps(pos, p, pairs, wall):
        return _overlaps(pos, p, pairs, wall, K, W, G, D)

    @jit
    def contact_list(pos, p, min_force):
        return _contact_list(pos, p, min_force, K, W, G, D)

    @jit
    def newton(pos, p, max_iter):
        return _newton(pos, p, max_iter, True, K, W, G, D)

    @jit
    def integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, check_every,
                  newton_every, newton_iter):
        return _integrate(pos, vel, p, dt, max_steps, energy_limit, newton_force, check_every,
                          newton_every, newton_iter, K, W, G, D)

    @jit
    def deposit(seed_words, trials, p, height, max_attempts, dt, max_steps, newton_force,
                check_every, newton_every, newton_iter, positions, converged, max_force, steps):
        return _deposit(seed_words, trials, p, height, max_attempts, dt, max_steps,
                        newton_force, check_every, newton_every, newton_iter, positions,
                        converged, max_force, steps, K, W, G, D)

    @jit
    def vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase):
        return _vibrate(pos, vel, p, dt, n_steps, amplitude, omega, phase, K, W, G, D)

    # The batch's parts as the batch calls them (the same argument types, literals included),
    # to be compiled by precompile and never called: the batch then finds them compiled, in
    # memory or in the on-disk cache, and does not type them again.
    @jit
    def newton_part(pos, p, max_iter):
        return _newton(pos, p, max_iter, False, K, W, G, D)

    @jit
    def basin_part(target, p):
        return _basin(target, p, K, W, G, D)

    @jit
    def start_part(seed_words, trial, stream, p, height, max_attempts, pos):
        stream_for(seed_words, trial, stream)
        return _sample(stream, p.diam, K, p.cell, height, max_attempts, pos)

    @jit
    def dynamics_part(pos, vel, fc, ft, inv_m, p, dt, steps, stop_force, offset, lam, vec, lam0,
                      size, root_stiff, root_free, sliding, room, reach):
        _advance(pos, vel, fc, ft, inv_m, p, dt, steps, stop_force, K, W, G, D)
        _potential_energy(pos, p, 0.0, K, W, G, D)
        _mechanical_energy(pos, vel, p, 0.0, K, W, G, D)
        _heads_to(_offsets(pos, pos, p, vec, offset), fc, p, lam, vec, lam0)
        return _settles(offset, vel, p, dt, lam, vec, lam0, size, root_stiff, root_free, sliding,
                        room, reach)

    return SimpleNamespace(forces=forces, vibrate=vibrate, conservative_forces=conservative_forces,
                           potential_energy=potential_energy, hessian=hessian, overlaps=overlaps,
                           contact_list=contact_list, newton=newton, integrate=integrate,
                           deposit=deposit, parts={"newton": newton_part, "basin": basin_part,
                                                   "start": start_part,
                                                   "dynamics": dynamics_part})


def kernels_for(scene) -> SimpleNamespace:
    """The compiled kernels of a scene's structure (docs/model.md, *Interactions*).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    types.SimpleNamespace
        ``forces(pos, vel, p, fc, ft)``, ``conservative_forces(pos, p, fc)``,
        ``potential_energy(pos, p)``, ``hessian(pos, p, min_force, keep, out)``,
        ``overlaps(pos, p, pairs, wall)``, ``contact_list(pos, p, min_force)``,
        ``newton(pos, p, max_iter)``, ``integrate(pos, vel, p, dt, max_steps, energy_limit,
        newton_force, check_every, newton_every, newton_iter)``, ``deposit(seed_words, trials,
        p, height, max_attempts, dt, max_steps, newton_force, check_every, newton_every,
        newton_iter, positions, converged, max_force, steps)`` (a batch of trials, :func:`_deposit`) and ``vibrate(pos,
        vel, p, dt, n_steps, amplitude, omega, phase)``, where ``p`` is the scene's
        :class:`~._model.Params` (``scene.params``); ``parts``, the batch's parts by name, to be
        compiled by :func:`precompile` and never called.
    """
    return kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity, scene.damping > 0.0)


def precompile(scene, parts=BATCH_PARTS) -> None:
    """Compile parts of a scene's batch kernel without running them (into the on-disk cache).

    On a machine's first run the batch kernel (``kernels_for(scene).deposit``) takes most of
    the compile: two workers that each compile a different part, and then the batch (which
    finds the parts compiled), start trials sooner than two workers that each compile all of
    it. The trials are the same bits either way: a part is the same function, typed as the
    batch types it.

    The start part also runs the seeded pilot of :func:`._start.acceptance_rate`, as the first
    batch does, which compiles the pilot's sampler.

    Parameters
    ----------
    scene : Scene
    parts : iterable of str, optional
        Names from :data:`BATCH_PARTS` (default all).

    Raises
    ------
    ValueError
        For a name that is not in :data:`BATCH_PARTS`.
    """
    parts = tuple(parts)
    unknown = [name for name in parts if name not in BATCH_PARTS]
    if unknown:
        raise ValueError(f"parts must be among {BATCH_PARTS}, got {unknown[0]!r}")
    k = kernels_for(scene)
    positions, params = numba.typeof(np.empty((1, 2))), numba.typeof(scene.params)
    vector, flags = numba.typeof(np.empty(1)), numba.typeof(np.empty(1, dtype=np.bool_))
    words = numba.typeof(np.empty(1, dtype=np.uint64))
    number, count = numba.float64, numba.int64
    types = {"newton": (positions, params, count), "basin": (positions, params),
             "start": (words, count, words, params, number, count, positions),
             "dynamics": (positions, positions, positions, positions, vector, params, number,
                          count, number, vector, vector, positions, number, vector, vector,
                          vector, flags, number, number)}
    for name in parts:
        k.parts[name].compile(types[name])
        if name == "start":
            acceptance_rate(scene)  # the sampler's Python form, which run_trials calls first
