"""The compiled kernels of one scene structure, as a bundle: the one place where the force
field (:mod:`._forcefield`), the Newton finish (:mod:`._finish`) and the integrator
(:mod:`._integrator`) are specialised on a structure.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

from ._finish import _newton
from ._forcefield import (_conservative_forces, _contact_list, _forces, _hessian, _overlaps,
                          _potential_energy)
from ._integrator import _deposit, _integrate, _vibrate
from ._jit import jit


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

    return SimpleNamespace(forces=forces, vibrate=vibrate, conservative_forces=conservative_forces,
                           potential_energy=potential_energy, hessian=hessian, overlaps=overlaps,
                           contact_list=contact_list, newton=newton, integrate=integrate,
                           deposit=deposit)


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
        :class:`~._model.Params` (``scene.params``).
    """
    return kernels(scene.cell.kernel_key, scene.has_walls, scene.has_gravity, scene.damping > 0.0)
