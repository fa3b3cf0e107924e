"""Relaxation and trials: the public wrappers around the compiled integrator."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._integrator import BLOWUP, CONVERGED
from ._kernels import kernels_for
from ._scene import Scene
from ._start import acceptance_rate
from ._stream import seed_words

__all__ = ["Deposition", "Relaxed", "Trials", "relax", "minimize", "run_trials", "time_step",
           "TimeStepError", "TIME_STEP_FRACTION"]

#: Default time step as a fraction of the shortest contact period 2 pi / omega_max. The stiffest
#: contact is a small disk on a wall (omega^2 = 4 eps_w / (m_s sigma_s^2 / 4) = 8 at eps_w = 2);
#: 1/10 of its period (omega dt = 0.63, dt = 0.222) keeps velocity Verlet's phase error near
#: 1.6 % and far from its stability limit (omega dt = 2). Where a trial ends depends on the
#: time step only through which basin the damped fall finds (the end point is a balanced
#: packing whatever dt), and the state distribution at 1/10 is that at 1/20 and at dt = 0.05
#: within sampling error: the benchmark's time-step table (N = 5, 100,000 trials per dt) and
#: its ``change`` runs (N = 5 and N = 7 against the engine at 1/20), docs/benchmarks.md.
TIME_STEP_FRACTION = 1.0 / 10.0
#: Newton finish: once the largest force is below NEWTON_FORCE m_s g the contact network is
#: looked at every NETWORK_CHECK_EVERY steps; Newton (NEWTON_ITER iterations) solves a network
#: that has lasted from one look to the next, and solves one again NEWTON_EVERY steps after its
#: last try (a failure, a saddle, or a point the motion no longer heads to).
NEWTON_FORCE = 1e-2
NETWORK_CHECK_EVERY = 20
NEWTON_EVERY = 200
NEWTON_ITER = 12
#: Trials per compiled call of :func:`run_trials` (a whole batch runs without Python per trial;
#: the chunks only let an interrupt through).
DEPOSIT_CHUNK = 256


class TimeStepError(RuntimeError):
    """The integration blew up (NaN or growing energy): the time step is too large."""


def time_step(scene: Scene, fraction: float = TIME_STEP_FRACTION) -> float:
    """Time step for a scene: ``fraction`` of the shortest contact period ``2 pi / omega_max``."""
    return fraction * 2.0 * math.pi / scene.max_frequency


class _Protocol:
    """What every protocol shares: the relaxation settings' checks and the plain-dict form.

    Subclasses are frozen dataclasses with ``max_steps``, ``time_step`` and ``newton`` fields
    and a class attribute ``name``; ``time_step_fraction`` is their default time step as a
    fraction of the shortest contact period (:func:`time_step`).
    """

    name = ""
    time_step_fraction = TIME_STEP_FRACTION

    def step_size(self, scene: Scene) -> float:
        """The time step on ``scene``: ``time_step``, or the protocol's default fraction.

        Always a float: an integer ``time_step`` would type the kernels' ``dt`` as int64, a
        specialisation of its own that no compiled share or cached signature provides.
        """
        if self.time_step is None:
            return time_step(scene, self.time_step_fraction)
        return float(self.time_step)

    def _check_relaxation(self):
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer)) \
                or self.max_steps < 1:
            raise ValueError(f"max_steps must be an integer >= 1, got {self.max_steps!r}")
        if self.time_step is not None and (
                isinstance(self.time_step, bool)
                or not isinstance(self.time_step, (int, float))
                or not 0 < self.time_step < math.inf):
            raise ValueError(
                f"time_step must be a positive finite number or None, got {self.time_step!r}")
        if not isinstance(self.newton, bool):
            raise ValueError(f"newton must be True or False, got {self.newton!r}")

    def to_dict(self) -> dict:
        """Plain dict with the protocol's ``name`` and settings."""
        return {"name": self.name, **dataclasses.asdict(self)}

    @classmethod
    def from_dict(cls, data: dict):
        """Inverse of :meth:`to_dict`; settings not given take their defaults."""
        data = dict(data)
        if data.pop("name", cls.name) != cls.name:
            raise ValueError(f"protocol: not a {cls.name} protocol: {data!r}")
        return cls(**data)


@dataclass(frozen=True)
class Deposition(_Protocol):
    """Gravitational deposition (docs/model.md): a uniform start at rest, damped dynamics to fmax.

    Parameters
    ----------
    max_steps : int
        Step budget of one trial; a trial that exhausts it is returned unconverged.
    time_step : float or None
        ``None``: :func:`time_step` of the scene (the documented rule).
    newton : bool
        Finish with Newton's method on the contact network once forces are small.
    """

    max_steps: int = 2_000_000
    time_step: float | None = None
    newton: bool = True

    name = "deposition"

    def __post_init__(self):
        self._check_relaxation()


@dataclass(frozen=True)
class Relaxed:
    """One relaxed packing.

    Attributes
    ----------
    positions : numpy.ndarray
        (n, 2) final positions.
    converged : bool
        Whether every net force fell below fmax within the step budget.
    steps : int
        Integration steps taken.
    max_force : float
        Largest net force (springs, walls, gravity) at the end.
    """

    positions: np.ndarray
    converged: bool
    steps: int
    max_force: float


@dataclass(frozen=True)
class Trials:
    """A batch of deposition trials: one row per trial index."""

    trial: np.ndarray
    positions: np.ndarray
    converged: np.ndarray
    max_force: np.ndarray
    steps: np.ndarray


def _check_positions(scene: Scene, positions) -> np.ndarray:
    pos = np.array(positions, dtype=np.float64, copy=True)
    if pos.shape != (scene.n, 2):
        raise ValueError(f"positions must have shape ({scene.n}, 2), got {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise ValueError("positions must be finite")
    return np.ascontiguousarray(pos)


def _newton_force(scene: Scene, protocol) -> float:
    """The force below which the Newton finish is tried (0: never, as without damping)."""
    weight = scene.gravity if scene.has_gravity else 1.0
    # without damping nothing settles: the finish's energy argument does not hold
    return NEWTON_FORCE * weight if protocol.newton and scene.damping > 0.0 else 0.0


def _blowup(scene: Scene, dt: float, steps: int) -> TimeStepError:
    return TimeStepError(
        f"time_step: the integration blew up after {steps} steps (the energy grew by more than "
        f"half its start value, or became NaN); dt = {dt:.3g} is too large for this scene, "
        f"use a time step below {time_step(scene):.3g}")


def _integrate(scene: Scene, pos: np.ndarray, protocol, vel: np.ndarray | None = None) -> Relaxed:
    """Damped dynamics from ``pos`` (moved in place) at velocities ``vel`` (default at rest)."""
    k = kernels_for(scene)
    vel = np.zeros_like(pos) if vel is None else vel
    params = scene.params
    dt = protocol.step_size(scene)
    e0 = k.potential_energy(pos, params)
    e0 += 0.5 * float(np.sum(params.mass[:, None] * vel * vel))
    energy_limit = e0 + 0.5 * abs(e0) + 1e-9
    status, steps, worst = k.integrate(pos, vel, params, dt, protocol.max_steps, energy_limit,
                                       _newton_force(scene, protocol), NETWORK_CHECK_EVERY,
                                       NEWTON_EVERY, NEWTON_ITER)
    if status == BLOWUP:
        raise _blowup(scene, dt, steps)
    return Relaxed(pos, status == CONVERGED, int(steps), math.sqrt(worst))


def relax(scene: Scene, positions, protocol: Deposition | None = None) -> Relaxed:
    """Damped dynamics from ``positions``, started at rest, to the model's (docs/model.md) stopping rule.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) start positions (overlaps allowed: they are pushed apart).
    protocol : Deposition, optional
        Step budget, time step and Newton finish; default ``Deposition()``.

    Returns
    -------
    Relaxed

    Raises
    ------
    TimeStepError
        If the integration blows up (NaN or growing energy).
    """
    protocol = protocol or Deposition()
    return _integrate(scene, _check_positions(scene, positions), protocol)


def minimize(scene: Scene, positions, protocol: Deposition | None = None) -> Relaxed:
    """Relax a packing that is already near balance: Newton first, the dynamics if that fails.

    Used to follow a packing as a parameter (gamma) changes; same result type as :func:`relax`.
    """
    protocol = protocol or Deposition()
    pos = _check_positions(scene, positions)
    k = kernels_for(scene)
    trial = pos.copy()
    if k.newton(trial, scene.params, 3 * NEWTON_ITER):
        fc = np.empty_like(trial)
        worst = k.conservative_forces(trial, scene.params, fc)
        return Relaxed(trial, True, 0, math.sqrt(worst))
    return _integrate(scene, pos, protocol)


def _check_trials(trials) -> np.ndarray:
    if isinstance(trials, range):
        idx = np.arange(trials.start, trials.stop, trials.step, dtype=np.int64)
    else:
        idx = np.asarray(trials)
        if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
            raise ValueError("trials must be a range or a 1-d sequence of integer trial indices")
        idx = idx.astype(np.int64)
    if idx.size and idx.min() < 0:
        raise ValueError("trials must be trial indices >= 0")
    return idx


def run_trials(scene: Scene, seed: int, trials, protocol: Deposition | None = None) -> Trials:
    """Run deposition trials; trial k's start comes from the stream of ``(seed, k)`` alone.

    Parameters
    ----------
    scene : Scene
    seed : int
        Campaign seed (>= 0).
    trials : range or sequence of int
        Trial indices. The result for trial k is bit-identical whatever range, batch, process
        or worker runs it.
    protocol : Deposition, optional
        ``None`` is gravitational deposition with its defaults.

    Returns
    -------
    Trials
        A start that hit its attempt cap (less than 1 in 1e6) is an unconverged trial with NaN
        positions, 0 steps and an infinite max_force: recorded, never dropped.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    protocol = protocol or Deposition()
    if not isinstance(protocol, Deposition):
        raise ValueError(f"protocol must be a Deposition (or None), got {type(protocol).__name__}")
    idx = _check_trials(trials)
    t = idx.size
    positions = np.full((t, scene.n, 2), np.nan)
    converged = np.zeros(t, dtype=bool)
    max_force = np.full(t, np.inf)
    steps = np.zeros(t, dtype=np.int64)
    if t == 0:
        return Trials(idx, positions, converged, max_force, steps)
    _, max_attempts = acceptance_rate(scene)
    dt = protocol.step_size(scene)
    deposit, words, newton_force = kernels_for(scene).deposit, seed_words(seed), _newton_force(
        scene, protocol)
    for a in range(0, t, DEPOSIT_CHUNK):  # compiled chunks; Ctrl-C is seen between them
        b = min(t, a + DEPOSIT_CHUNK)
        blown = deposit(words, idx[a:b], scene.params, scene.height, max_attempts, dt,
                        protocol.max_steps, newton_force, NETWORK_CHECK_EVERY, NEWTON_EVERY,
                        NEWTON_ITER, positions[a:b], converged[a:b], max_force[a:b], steps[a:b])
        if blown >= 0:
            raise _blowup(scene, dt, int(steps[a + blown]))
    return Trials(idx, positions, converged, max_force, steps)
