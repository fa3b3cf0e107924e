"""The Newton finish (docs/model.md, *Newton finish*): it never stops on a saddle, its settling
bound is the analytic one for a disk on the floor, and its trials end as plain MD's do."""

import math
import types
from pathlib import Path

import naive
import numba
import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene, Walls, relax, run_trials, time_step
from mspackings.enumerate import _finish, _integrator, _relax
from mspackings.enumerate._integrator import CONVERGED
from mspackings.enumerate._kernels import kernels
from mspackings.stability import analyze, dynamical_matrix, same_spectrum, zero_tolerance

from tolerances import ANALYTIC_BALANCE, SAME_PACKING

N7 = dict(n=7, width=4.25314)
#: Starts whose trajectories pass the saddle between a state and its mirror image (written by
#: ``data/saddle_reference.py``, which says where they come from).
SADDLE = np.load(Path(__file__).parent / "data" / "saddle_starts.npz")


def _lowest_eigenvalue(scene, pos):
    """The lowest eigenvalue of D, and minus the zero tolerance below which it is a saddle's."""
    lam = np.linalg.eigvalsh(dynamical_matrix(scene, pos))
    return lam[0], -zero_tolerance(scene.gamma, max(abs(lam[0]), abs(lam[-1])))


def test_newton_refuses_a_balanced_saddle():
    scene = Scene(n=2, width=3.0, ratio=1.0)
    k = kernels(Walls.kernel_key, True, True, True)
    column = naive.balanced_column(scene.width, scene.gravity, scene.wall_energy)
    fc = np.empty_like(column)
    assert math.sqrt(k.conservative_forces(column, scene.params, fc)) < ANALYTIC_BALANCE
    assert np.linalg.eigvalsh(dynamical_matrix(scene, column))[0] < -1e-4  # a saddle
    # started on the column itself Newton converges at once: only the curvature can refuse it
    trial = column.copy()
    assert not k.newton(trial, scene.params, 36)
    np.testing.assert_array_equal(trial, column)
    near = column + [[0.0, 0.0], [1e-5, 0.0]]  # Newton from here converges onto the column
    trial = near.copy()
    assert not k.newton(trial, scene.params, 36)
    np.testing.assert_array_equal(trial, near)  # refused: left as it was


def _settles_at_for(scene):
    key = scene.cell.kernel_key  # a compile-time literal, as the kernels' closures pass it

    @numba.njit
    def settles_at(pos, vel, target, p, time_left):
        return _finish._settles_at(pos, vel, target, p, time_left, key, True, True, True)

    return settles_at


def test_settling_bound_is_the_analytic_one_for_a_disk_on_the_floor():
    # one small disk resting on the floor: vertical stiffness 4 eps_w / d^2 = 8 on a unit mass,
    # overlap g / 8. Bouncing with speed v its centre moves by at most v / sqrt(8) (the harmonic
    # amplitude, which the bound gives exactly: E = v^2 / 2, the floor's gradient (0, 1) lies
    # on the mode of eigenvalue 8), so the contact cannot open while v / sqrt(8) < g / 8; the
    # kernel asks half that (its safety factor 2): v < sqrt(8) g / 16.
    # Sliding is undamped and moves no floor gap: it counts against the walls, 0.5 away, as
    # v_x t over the time t left.
    scene = Scene(n=1, width=2.0)
    g = scene.gravity
    rest = np.array([[1.0, 0.5 - g / 8]])
    settles_at = _settles_at_for(scene)
    bounce = math.sqrt(8.0) * g / 16
    for vy, expected in ((0.95 * bounce, True), (1.05 * bounce, False)):
        assert settles_at(rest, np.array([[0.0, vy]]), rest, scene.params, 0.0) is expected
    slide = 0.5 / (2 * 100.0)  # reaches half the wall gap in t = 100
    for t, expected in ((90.0, True), (110.0, False)):
        assert settles_at(rest, np.array([[slide, 0.0]]), rest, scene.params, t) is expected


def test_a_free_slider_is_not_held_against_the_time_left():
    # a lone disk on the floor sliding at v: it touches nothing but the floor, so its x is a
    # free slide. With energy E = v^2/2 its floor gap moves by at most sqrt(2E)/sqrt(8) and it
    # overlaps anything it runs into by at most sqrt(2E) a/sqrt(eps_w): the slide needs no time
    # bound when the gaps hold (twice) and its slack along x exceeds four times that overlap.
    # In a cell barely wider than the disk the slack is too small: the time bound applies again.
    scene = Scene(n=1, width=2.0)
    g = scene.gravity
    rest = np.array([[1.0, 0.5 - g / 8]])
    settles_at = _settles_at_for(scene)
    floor_limit = math.sqrt(8.0) * g / 16  # 2 v / sqrt(8) < g / 8
    for v, expected in ((0.95 * floor_limit, True), (1.05 * floor_limit, False)):
        assert settles_at(rest, np.array([[v, 0.0]]), rest, scene.params, 1e9) is expected
    v = 1e-5
    reach = 0.5 / math.sqrt(scene.wall_energy)
    for slack, expected in ((5 * reach * v, True), (3 * reach * v, False)):
        narrow = Scene(n=1, width=1.0 + slack)
        at = np.array([[0.5 * narrow.width, 0.5 - g / 8]])
        # the same compiled function: the boundary and structure are those of ``scene``
        assert settles_at(at, np.array([[v, 0.0]]), at, narrow.params, 1e9) is expected
        assert settles_at(at, np.array([[v, 0.0]]), at, narrow.params, 0.0)  # no time: no slide


def _same_end(scene, fast, slow):
    """The finish's packing is plain MD's: MS, one network and spectrum, the same positions."""
    a, b = analyze(scene, fast.positions), analyze(scene, slow.positions)
    assert a.stable and b.stable and np.array_equal(a.rattlers, b.rattlers)
    assert a.contact_set() == b.contact_set() and same_spectrum(a.eigenvalues, b.eigenvalues)
    assert np.abs(fast.positions - slow.positions)[~a.rattlers].max() <= SAME_PACKING
    return a


def _row(trials):
    """Trial 0 of a batch, as :func:`relax` returns one."""
    return types.SimpleNamespace(positions=trials.positions[0], steps=int(trials.steps[0]))


@pytest.mark.parametrize("trial", [14, 130])
def test_trials_with_a_sliding_rattler_end_as_plain_md_does(trial):
    # seed 2009, N = 7: a rattler slides on the floor while the rest settles; the finish takes
    # the packing long before plain MD (whose rattler ends wherever it has slid to) stops
    scene = Scene(**N7)
    fast = run_trials(scene, 2009, [trial])
    slow = run_trials(scene, 2009, [trial], Deposition(newton=False))
    assert _same_end(scene, _row(fast), _row(slow)).n_rattlers > 0
    assert 2 * fast.steps[0] < slow.steps[0]


def _saddle_scene_and_time_step():
    scene = Scene(n=int(SADDLE["n"]), width=float(SADDLE["width"]))
    dt = time_step(scene, float(SADDLE["time_step_fraction"]))
    return scene, dt


@pytest.mark.parametrize("row", range(len(SADDLE["positions"])))
def test_trials_near_a_saddle_end_as_plain_md_does(row):
    # at the time step they were found with, these trajectories pass the saddle between a
    # state and its mirror image, a balanced point Newton converges to as readily as to a
    # minimum (the next test shows it does)
    scene, dt = _saddle_scene_and_time_step()
    start = SADDLE["positions"][row]
    fast = relax(scene, start, Deposition(time_step=dt))
    slow = relax(scene, start, Deposition(time_step=dt, newton=False))
    _same_end(scene, fast, slow)
    assert fast.steps < slow.steps  # the finish still shortened the trial


def _finish_taking_any_newton_point(scene, minimum_only):
    """The integrator with its finish reduced to Newton's method: the first balanced point
    Newton finds on a network that has lasted ends the trial, with ``_newton``'s curvature
    check as ``minimum_only`` says and neither the basin's saddle test nor the settling bound
    after it (a copy compiled here; the package is left as it is)."""
    source = _integrator._integrate.py_func
    assert {"_newton", "_basin", "_settles"} <= set(source.__code__.co_names)

    @numba.njit
    def newton(pos, p, max_iter, _, geometry, walls, gravity, damping):
        return _finish._newton(pos, p, max_iter, minimum_only, geometry, walls, gravity, damping)

    @numba.njit
    def no_saddle(target, p, geometry, walls, gravity, damping):
        return (False,) + _finish._basin(target, p, geometry, walls, gravity, damping)[1:]

    @numba.njit
    def settles(*args):
        return True

    variant = numba.njit(types.FunctionType(
        source.__code__, {**source.__globals__, "_newton": newton, "_basin": no_saddle,
                          "_settles": settles}, source.__name__))
    key = scene.cell.kernel_key

    @numba.njit
    def integrate(pos, vel, p, dt, newton_force):
        return variant(pos, vel, p, dt, 2_000_000, np.inf, newton_force,
                       _relax.NETWORK_CHECK_EVERY, _relax.NEWTON_EVERY, _relax.NEWTON_ITER,
                       key, True, True, True)

    return integrate


@pytest.mark.parametrize("minimum_only", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_a_finish_without_the_curvature_check_stops_on_the_saddle(minimum_only):
    # the regression above has the power to fail: from its starts, a finish that takes any
    # point Newton converges to stops every trial on the saddle; with Newton's curvature check
    # on, the same finish ends on a minimum
    scene, dt = _saddle_scene_and_time_step()
    integrate = _finish_taking_any_newton_point(scene, minimum_only)
    for start in SADDLE["positions"]:
        pos, vel = start.copy(), np.zeros_like(start)
        status, _, _ = integrate(pos, vel, scene.params, dt,
                                 _relax.NEWTON_FORCE * scene.gravity)
        assert status == CONVERGED
        lowest, saddle_below = _lowest_eigenvalue(scene, pos)
        assert bool(lowest < saddle_below) == (not minimum_only), lowest


def test_no_converged_n7_trial_is_a_saddle():
    # the oracle is plain MD: on these 4000 trials it ends every one MS (measured), so the
    # finish may leave neither a saddle nor any other non-MS packing
    scene = Scene(**N7)
    out = run_trials(scene, 1, range(4000))
    assert out.converged.all()
    saddles, not_ms = [], []
    for k in range(4000):
        lowest, saddle_below = _lowest_eigenvalue(scene, out.positions[k])
        if lowest < saddle_below:
            saddles.append(k)
        if not analyze(scene, out.positions[k]).stable:
            not_ms.append(k)
    assert saddles == [] and not_ms == []
