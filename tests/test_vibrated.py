"""The vibrated-bed protocol (docs/model.md, *Vibrated bed*): its stages in physical units,
the moving floor as the only source of energy, continuity across stages, and reproducible
chains of cycles."""

import math

import naive
import numpy as np
import pytest

from mspackings.enumerate import (STANDARD_GRAVITY, VIBRATED_TIME_STEP_FRACTION, Scene, Vibrated,
                                  kernels_for, random_start, relax, run_chain, run_vibrated,
                                  time_step, trial_rng, vibrate_cycle)
from mspackings.stability import analyze

from tolerances import ROUNDING, ROUNDING_FLOOR, VERLET_ENERGY_RTOL, WHOLE_STEPS_RTOL

SCENE = Scene(n=4, width=2.65)
VIB = Vibrated(small_diameter=4.0, chains=3)


def test_time_unit_and_amplitudes():
    scene = Scene(n=4, width=2.65, gamma=1.85e-3)
    t0 = VIB.time_unit(scene)
    assert t0 == pytest.approx(math.sqrt(1.85e-3 * 4e-3 / STANDARD_GRAVITY), rel=ROUNDING)
    shake, rest, tap = VIB.stages(scene)
    # back to physical units: A sigma_s (2 pi f)^2 / g is the peak acceleration asked for
    for (name, amp, omega, steps, dt), f, accel, seconds in ((shake, 50, 10.0, 0.1), (tap, 400, 0.5, 0.5)):
        assert omega / t0 == pytest.approx(2 * math.pi * f)
        assert amp * 4e-3 * (2 * math.pi * f) ** 2 / STANDARD_GRAVITY == pytest.approx(accel)
        # a whole number of periods (5 and 200 here), in steps no longer than the protocol's
        assert steps * dt * t0 == pytest.approx(seconds, rel=ROUNDING)
        dt_max = time_step(scene, VIBRATED_TIME_STEP_FRACTION)  # 1/20 of the shortest period
        assert dt_max * (1 - 1.0 / steps) < dt <= dt_max
    assert rest[1] == 0.0 and rest[4] == time_step(scene, VIBRATED_TIME_STEP_FRACTION)
    assert rest[3] * rest[4] * t0 == pytest.approx(0.4, rel=WHOLE_STEPS_RTOL)
    # stage lengths round to whole periods; less than one period is refused in one line
    odd = Vibrated(small_diameter=4.0, shake_seconds=0.104).stages(scene)[0]
    assert odd[3] * odd[4] * t0 == pytest.approx(0.1, rel=ROUNDING)
    with pytest.raises(ValueError, match="shake_seconds: 0.005 s at 50 Hz is less than one period"):
        Vibrated(small_diameter=4.0, shake_seconds=0.005).stages(scene)
    with pytest.raises(ValueError, match="small_diameter"):
        Vibrated(small_diameter=0.0)
    with pytest.raises(ValueError, match="chains"):
        Vibrated(small_diameter=4.0, chains=0)
    # a cycle too long to run (stages of hours, or a tiny gamma) is refused in one line
    with pytest.raises(ValueError, match="small_diameter: a cycle of"):
        Vibrated(small_diameter=4.0, rest_seconds=1e5).stages(scene)


def _floor_energy_balance(dt, start):
    scene = Scene(n=4, width=2.65, damping=0.0)
    k = kernels_for(scene)
    pos = start.copy()
    pos[:, 1] -= pos[:, 1].min() - 0.5  # the lowest disk touches the floor
    vel = np.zeros_like(pos)
    d, m = scene.diameters, scene.masses
    e0 = naive.energy(pos, d, m, scene.width, scene.gravity)  # independent of the kernels
    amp, omega, phase = 0.05, 0.6, 0.3
    steps = int(round(60.0 / dt))
    work, e1 = k.vibrate(pos, vel, scene.params, dt, steps, amp, omega, phase)
    y_f = amp * (math.sin(omega * steps * dt + phase) - math.sin(phase))  # the floor at the end
    e1_ref = naive.moving_floor_energy(pos, vel, d, m, scene.width, scene.gravity, y_f)
    assert e1 == pytest.approx(e1_ref, rel=ROUNDING, abs=ROUNDING_FLOOR)
    return e1_ref - e0, work


def test_vibrated_floor_is_the_only_energy_source():
    # without damping the energy gained equals the work of the floor: within 2 % of that work
    # at dt = 0.01 from every start, and less, summed over 20 starts (drawn by the literal
    # sampler), at dt = 0.01 than at 0.04. The order of the error is not established, and this
    # test does not claim it: one trajectory's error scatters by a factor of ten either way
    # between time steps, and the sum over 60 starts fell 4.4, 1.4 and 4.0 times per halving
    # from dt = 0.04 to 0.005 (60 time units), while over 5 time units it grew from 0.02 to
    # 0.01 (an open question about the floor's work accounting, not about deposition). The
    # line, 2 over two halvings, only asks that the error falls.
    scene = Scene(n=4, width=2.65, damping=0.0)
    rng = np.random.default_rng(12)
    errors = {0.04: 0.0, 0.01: 0.0}
    for _ in range(20):
        start = naive.rejection_start(rng, scene.diameters, scene.width, scene.height)
        for dt in errors:
            gain, work = _floor_energy_balance(dt, start)
            assert abs(work) > 1e-3
            errors[dt] += abs(gain - work)
            if dt == 0.01:
                assert abs(gain - work) < 0.02 * abs(work)
    assert errors[0.01] < errors[0.04] / 2
    # a still floor: conserved without damping, never gained with it
    for damping in (0.0, 0.25):
        scene = Scene(n=4, width=2.65, damping=damping)
        k = kernels_for(scene)
        pos = random_start(scene, trial_rng(4, 2))
        vel = np.zeros_like(pos)
        e0 = k.potential_energy(pos, scene.params)
        work, e1 = k.vibrate(pos, vel, scene.params, 0.01, 5000, 0.0, 1.0, 0.0)
        assert work == 0.0
        if damping == 0.0:
            assert e1 == pytest.approx(e0, rel=VERLET_ENERGY_RTOL)
        else:
            assert e1 < e0


def test_floor_is_continuous_across_stage_boundaries():
    # the energy a stage ends with (floor where it is then) is the energy the next starts with
    # (floor at y = 0): the floor ends every stage at y_f = 0. A floor that jumped would change
    # the energy of the floor springs; a bed resting on the floor (Gamma 0.8 lifts nothing)
    # shows it (stages of fractional periods would leave a jump of 2e-4 sigma_s, 1e-5 of the
    # energy)
    scene = Scene(n=4, width=2.65)
    start = relax(scene, random_start(scene, trial_rng(3, 1))).positions
    gentle = Vibrated(small_diameter=4.0, max_steps=1, shake_acceleration=0.8,
                      tap_acceleration=0.8)
    log = []
    vibrate_cycle(scene, start, gentle, trial_rng(5, 0), energy_log=log)
    for (_, _, _, after), (_, _, before, _) in zip(log, log[1:]):
        assert before == pytest.approx(after, rel=ROUNDING)
    # without damping each stage's energy gain is the floor's work, to O(dt^2), over the cycle
    scene = Scene(n=4, width=2.65, damping=0.0)
    mismatch = []
    for dt in (0.02, 0.01):
        log = []
        vibrate_cycle(scene, start, Vibrated(small_diameter=4.0, time_step=dt, max_steps=1),
                      trial_rng(5, 0), energy_log=log)
        assert [row[0] for row in log] == ["shake", "rest", "tap"]
        shake_work = log[0][1]
        assert abs(shake_work) > 1e-3  # the shake throws the bed
        mismatch.append(sum(abs(after - before - work) for _, work, before, after in log))
    assert mismatch[1] < 0.02 * abs(shake_work)
    assert mismatch[1] < mismatch[0] / 3  # second order in dt


def test_vibrated_chains_reproducible_and_stable():
    a = run_vibrated(SCENE, 11, 4, VIB)
    b = run_vibrated(SCENE, 11, 4, VIB)
    assert np.array_equal(a.trial, np.arange(12))
    assert np.array_equal(a.positions, b.positions)
    # a chain split at any cycle continues bit-identically from its end packing
    first, end = run_chain(SCENE, 11, 1, range(2), VIB)
    rest, _ = run_chain(SCENE, 11, 1, range(2, 4), VIB, start=end)
    assert np.array_equal(np.concatenate([first.positions, rest.positions]), a.positions[1::3])
    assert np.array_equal(rest.trial, [7, 10])
    assert a.converged.all()
    stable = [analyze(SCENE, p) for p in a.positions]
    assert sum(s.stable for s in stable) >= 10
    for s, p in zip(stable, a.positions):  # every MS packing is in force balance
        if s.stable:
            assert s.max_force < SCENE.fmax
    # the shake moves the bed: successive cycles of a chain are not all one packing
    assert len({tuple(np.round(np.sort(p[:, 1]), 6)) for p in a.positions[0::3]}) > 1
    log = []
    vibrate_cycle(SCENE, a.positions[0], VIB, trial_rng(0, 0), energy_log=log)
    assert [row[0] for row in log] == ["shake", "rest", "tap"]
    assert log[0][1] > 0 and log[1][1] == 0.0  # energy comes in while shaking, none at rest
    with pytest.raises(ValueError, match="start"):
        run_chain(SCENE, 11, 0, range(2, 3), VIB)
    with pytest.raises(ValueError, match="chain"):
        run_chain(SCENE, 11, 3, range(2), VIB)
