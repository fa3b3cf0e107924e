"""The vibrated-bed protocol: chains of shake, rest and tap cycles on a moving floor.

After the experiment of Gao et al. (2009): the floor moves vertically, first with a large
amplitude (50 Hz for 100 ms) to randomise the bed, then it rests under gravity (400 ms), then a
small amplitude (400 Hz for 500 ms), then the bed relaxes to the force threshold and the usual
stability test follows. Each cycle starts from the previous cycle's packing; a campaign runs K
independent chains, and trial ``t = j K + c`` is cycle ``j`` of chain ``c``.

Physical times map to reduced ones through ``t0 = sqrt(gamma sigma_s / g)`` (the reduced time
unit in seconds, with ``k = eps / sigma_s^2`` and ``gamma = m_s g / (k sigma_s)``). Amplitudes
are dimensionless peak accelerations ``Gamma = A (2 pi f)^2 / g``; in reduced units
``A / sigma_s = Gamma gamma / (2 pi f t0)^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._kernels import kernels_for
from ._relax import Relaxed, TimeStepError, Trials, _check_positions, _integrate, _Protocol
from ._scene import Scene
from ._start import random_start, trial_rng

__all__ = ["Vibrated", "vibrate_cycle", "run_chain", "run_vibrated", "STANDARD_GRAVITY",
           "VIBRATED_STREAM", "VIBRATED_TIME_STEP_FRACTION"]

#: g in m/s^2, for the map from seconds to reduced time.
STANDARD_GRAVITY = 9.80665
#: First spawn-key entry of the vibrated protocol's random streams (apart from deposition's).
VIBRATED_STREAM = 0x76696272
#: A cycle longer than this many steps is refused (the time unit is tiny at small gamma).
MAX_CYCLE_STEPS = 200_000_000
#: The vibrated bed's default time step, as a fraction of the shortest contact period: 1/20
#: (dt = 0.111 in the walled cell), where its cycle statistics and energy balance were measured
#: (docs/benchmarks.md, *Experiments*); deposition's 1/10 was tested on the deposition protocol only.
VIBRATED_TIME_STEP_FRACTION = 1.0 / 20.0


def _positive(name, value, *, integer=False, low=0.0, low_open=True):
    ok_type = (isinstance(value, (int, np.integer)) if integer
               else isinstance(value, (int, float, np.integer, np.floating)))
    if isinstance(value, bool) or not ok_type or not math.isfinite(value) \
            or (value <= low if low_open else value < low):
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{name} must be {kind} {'>' if low_open else '>='} {low:g}, got {value!r}")


@dataclass(frozen=True)
class Vibrated(_Protocol):
    """The vibrated-bed protocol (see the module text); settings in physical units.

    Parameters
    ----------
    small_diameter : float
        sigma_s in millimetres: with gamma it sets the time unit ``t0 = sqrt(gamma sigma_s / g)``.
        Required.
    chains : int
        Independent chains K; trial ``t = j K + c`` is cycle ``j`` of chain ``c``.
    shake_frequency, shake_seconds, shake_acceleration : float
        First stage: Hz, s, peak acceleration ``Gamma = A (2 pi f)^2 / g``. The default
        ``Gamma = 10`` (> 1) throws the bed off the floor (about 1 mm of amplitude at 50 Hz).
    rest_seconds : float
        Second stage: the floor still, the bed settles under gravity.
    tap_frequency, tap_seconds, tap_acceleration : float
        Third stage; the default ``Gamma = 0.5`` (< 1) never lifts the bed off the floor.
    max_steps, time_step, newton
        The final relaxation to fmax, as in :class:`Deposition`; the time step also drives the
        vibration. ``None``: ``VIBRATED_TIME_STEP_FRACTION`` (1/20) of the shortest contact
        period, half deposition's: the driven bed's distribution was measured there.
    """

    small_diameter: float
    chains: int = 8
    shake_frequency: float = 50.0
    shake_seconds: float = 0.1
    shake_acceleration: float = 10.0
    rest_seconds: float = 0.4
    tap_frequency: float = 400.0
    tap_seconds: float = 0.5
    tap_acceleration: float = 0.5
    max_steps: int = 2_000_000
    time_step: float | None = None
    newton: bool = True

    name = "vibrated"
    time_step_fraction = VIBRATED_TIME_STEP_FRACTION

    def __post_init__(self):
        _positive("small_diameter", self.small_diameter)
        _positive("chains", self.chains, integer=True, low=1, low_open=False)
        for f in ("shake_frequency", "tap_frequency"):
            _positive(f, getattr(self, f))
        for f in ("shake_seconds", "rest_seconds", "tap_seconds", "shake_acceleration",
                  "tap_acceleration"):
            _positive(f, getattr(self, f), low_open=False)
        self._check_relaxation()

    def time_unit(self, scene: Scene) -> float:
        """``t0 = sqrt(gamma sigma_s / g)`` in seconds."""
        return math.sqrt(scene.gamma * self.small_diameter * 1e-3 / STANDARD_GRAVITY)

    def stages(self, scene: Scene) -> list[tuple[str, float, float, int, float]]:
        """The floor motion of one cycle in reduced units: (name, amplitude, omega, steps, dt).

        A moving stage lasts a whole number of floor periods (its seconds times its frequency,
        rounded half up to a whole number, at least one) and takes its own time step, the
        largest not above the protocol's that divides that duration into whole steps. The floor
        ``y_f = A (sin(omega t + phi) - sin phi)`` then ends every stage where the next one
        starts, at y_f = 0: a stage cut at a step count of its own would leave the floor up to
        ``2 A`` away and the next stage would move it back in one step.

        Raises
        ------
        ValueError
            If the scene has no walls or gravity, a moving stage is shorter than one period,
            or a cycle would exceed MAX_CYCLE_STEPS.
        """
        if not (scene.has_walls and scene.has_gravity):
            raise ValueError("protocol: the vibrated protocol needs a walled scene with gravity")
        t0 = self.time_unit(scene)
        dt = self.step_size(scene)
        out = []
        for name, f, seconds, accel in (
                ("shake", self.shake_frequency, self.shake_seconds, self.shake_acceleration),
                ("rest", 1.0, self.rest_seconds, 0.0),
                ("tap", self.tap_frequency, self.tap_seconds, self.tap_acceleration)):
            omega = 2.0 * math.pi * f * t0
            amplitude = accel * scene.gamma / omega ** 2
            if amplitude == 0.0 or seconds == 0.0:
                out.append((name, 0.0, omega, int(round(seconds / t0 / dt)), dt))
                continue
            periods = math.floor(seconds * f + 0.5)
            if periods < 1:
                raise ValueError(
                    f"{name}_seconds: {seconds:g} s at {f:g} Hz is less than one period; a moving "
                    f"stage lasts a whole number of periods (at least {1 / f:g} s)")
            duration = periods * 2.0 * math.pi / omega
            steps = max(1, round(duration / dt))
            if duration / steps > dt:
                steps += 1
            out.append((name, amplitude, omega, steps, duration / steps))
        total = sum(s[3] for s in out)
        if total > MAX_CYCLE_STEPS:
            raise ValueError(
                f"small_diameter: a cycle of {total} steps (t0 = {t0:.3g} s at gamma "
                f"{scene.gamma:g}) exceeds {MAX_CYCLE_STEPS}; use shorter stages or a larger gamma")
        return out


def vibrate_cycle(scene: Scene, positions, protocol: Vibrated, rng: np.random.Generator,
                  *, energy_log: list | None = None) -> Relaxed:
    """One cycle from ``positions``: shake, rest, tap (random floor phases), relax to fmax.

    Parameters
    ----------
    scene : Scene
    positions : array_like
        (n, 2) the previous packing (or a start).
    protocol : Vibrated
    rng : numpy.random.Generator
        The cycle's stream: it draws the phase of each moving stage.
    energy_log : list, optional
        Receives one (stage, floor work, energy before, energy after) per stage.

    Returns
    -------
    Relaxed

    Raises
    ------
    TimeStepError
        If the dynamics blows up.
    """
    pos = _check_positions(scene, positions)
    k = kernels_for(scene)
    vel = np.zeros_like(pos)
    params = scene.params
    phases = rng.uniform(0.0, 2.0 * math.pi, size=2)
    moving = iter(phases)
    for name, amplitude, omega, steps, stage_dt in protocol.stages(scene):
        phase = next(moving) if amplitude > 0 else 0.0
        before = (k.potential_energy(pos, params)
                  + 0.5 * float(np.sum(params.mass[:, None] * vel * vel)))
        work, after = k.vibrate(pos, vel, params, stage_dt, steps, amplitude, omega, phase)
        if not (np.all(np.isfinite(pos)) and math.isfinite(after)):
            raise TimeStepError(f"time_step: the {name} stage blew up; its dt = {stage_dt:.3g} "
                                f"is too large")
        if energy_log is not None:
            energy_log.append((name, work, before, after))
    return _integrate(scene, pos, protocol, vel)


def _chain_start(scene: Scene, seed: int, chain: int) -> np.ndarray:
    start = random_start(scene, trial_rng(seed, VIBRATED_STREAM, chain))
    return np.full((scene.n, 2), np.nan) if start is None else start


def run_chain(scene: Scene, seed: int, chain: int, cycles: range, protocol: Vibrated,
              start=None) -> tuple[Trials, np.ndarray]:
    """Cycles ``cycles`` of chain ``chain``: trial ``j K + chain`` for each cycle ``j``.

    Parameters
    ----------
    scene : Scene
    seed : int
        Campaign seed.
    chain : int
        Chain index, ``0 <= chain < protocol.chains``.
    cycles : range
        Consecutive cycles (step 1).
    protocol : Vibrated
    start : array_like, optional
        The packing the first cycle starts from; required unless ``cycles`` starts at 0, where
        the chain's own uniform start is drawn from ``(seed, chain)``.

    Returns
    -------
    trials : Trials
        One row per cycle (trial indices ``j K + chain``).
    end : numpy.ndarray
        The packing the next cycle starts from (NaN while the chain's start failed).
    """
    if not isinstance(protocol, Vibrated):
        raise ValueError(f"protocol must be a Vibrated protocol, got {type(protocol).__name__}")
    if isinstance(chain, bool) or not isinstance(chain, (int, np.integer)) \
            or not 0 <= chain < protocol.chains:
        raise ValueError(f"chain must be an integer in [0, {protocol.chains}), got {chain!r}")
    if not isinstance(cycles, range) or cycles.step != 1 or cycles.start < 0:
        raise ValueError("cycles must be a range of consecutive cycle indices >= 0")
    if start is None:
        if cycles.start != 0:
            raise ValueError("start: the packing of the previous cycle is required after cycle 0")
        pos = _chain_start(scene, seed, chain)
    else:
        pos = np.array(start, dtype=np.float64)
        if pos.shape != (scene.n, 2):
            raise ValueError(f"start must have shape ({scene.n}, 2), got {pos.shape}")
    protocol.stages(scene)  # refuse an unworkable scene before any work
    t = len(cycles)
    trial = np.array([j * protocol.chains + chain for j in cycles], dtype=np.int64)
    positions = np.full((t, scene.n, 2), np.nan)
    converged = np.zeros(t, dtype=bool)
    max_force = np.full(t, np.inf)
    steps = np.zeros(t, dtype=np.int64)
    for row, j in enumerate(cycles):
        if not np.all(np.isfinite(pos)):
            continue  # a chain whose start failed stays unconverged
        res = vibrate_cycle(scene, pos, protocol, trial_rng(seed, VIBRATED_STREAM, chain, j))
        pos = res.positions
        positions[row] = pos
        converged[row] = res.converged
        max_force[row] = res.max_force
        steps[row] = res.steps
    return Trials(trial, positions, converged, max_force, steps), pos.copy()


def run_vibrated(scene: Scene, seed: int, cycles: int, protocol: Vibrated) -> Trials:
    """The first ``cycles`` cycles of every chain, as trials ``0 .. cycles K - 1`` in order."""
    _positive("cycles", cycles, integer=True, low=0, low_open=False)
    parts = [run_chain(scene, seed, c, range(cycles), protocol)[0] for c in range(protocol.chains)]
    order = np.argsort(np.concatenate([p.trial for p in parts]), kind="stable")

    def cat(name):
        return np.concatenate([getattr(p, name) for p in parts])[order]
    return Trials(cat("trial"), cat("positions"), cat("converged"), cat("max_force"), cat("steps"))
