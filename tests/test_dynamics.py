"""The force field and the integrator against independent oracles: forces as minus the gradient
of a plain energy, energy conservation to second order in dt, analytic rest positions, and the
compiled integrator as one plain velocity-Verlet loop."""

import naive
import numpy as np
import pytest

from mspackings.enumerate import (Deposition, Params, Scene, Walls, kernels_for, relax,
                                  run_trials, time_step)
from mspackings.enumerate import _finish, _forcefield
from mspackings.enumerate._integrator import BUDGET
from mspackings.enumerate._kernels import kernels

from tolerances import ANALYTIC_REST_ATOL, FD_FORCE_ATOL, ROUNDING

N7 = dict(n=7, width=4.25314)


@pytest.mark.parametrize("walls", [True, False])
def test_forces_are_minus_the_gradient_of_an_independent_energy(rng, walls):
    scene = Scene(n=6, width=3.0, gamma=0.01)
    k = kernels(Walls.kernel_key, walls, walls, True)
    d, m = scene.diameters, scene.masses
    for _ in range(20):
        pos = naive.away_from_edges(rng, d, 3.0, edge=0.3, top=2.0, margin=1e-4, overlaps=2)
        fc = np.empty_like(pos)
        p = Params(d, m, scene.cell.params, scene.gamma if walls else 0.0, 2.0, 0.25, scene.fmax)
        k.conservative_forces(pos, p, fc)
        ref = naive.fd_forces(pos, d, m, 3.0, scene.gamma, walls=walls)
        np.testing.assert_allclose(fc, ref, atol=FD_FORCE_ATOL)
        e = k.potential_energy(pos, p)
        assert e == pytest.approx(naive.energy(pos, d, m, 3.0, scene.gamma, walls=walls),
                                  rel=ROUNDING)


def test_energy_is_conserved_without_damping_to_second_order_in_dt():
    scene = Scene(n=4, width=2.5, damping=0.0, gamma=0.01)
    k = kernels(Walls.kernel_key, True, True, False)
    m = scene.masses
    p = scene.params._replace(fmax=0.0)
    start = np.array([[0.6, 0.6], [1.8, 0.7], [1.0, 1.7], [1.9, 2.0]])
    errors = []
    for dt in (0.04, 0.02):
        pos, vel = start.copy(), np.zeros_like(start)
        e0 = k.potential_energy(pos, p)
        worst, lowest = 0.0, np.inf
        for _ in range(int(round(30 / dt))):  # falls and collisions, before chaos sets in
            status, _, _ = k.integrate(pos, vel, p, dt, 1, 1e9, 0.0, 1, 1, 1)
            assert status == BUDGET
            e = k.potential_energy(pos, p) + 0.5 * np.sum(m[:, None] * vel**2)
            worst = max(worst, abs(e - e0) / e0)
            lowest = min(lowest, pos[:, 1].min())
        assert lowest < 0.5  # a disk did hit the floor
        errors.append(worst)
    assert errors[0] < 1e-3
    assert 2.5 < errors[0] / errors[1] < 6.5  # velocity Verlet: error ~ dt^2


def test_one_disk_rests_at_the_analytic_height():
    for ratio, n in ((1.0, 1), (1.252, 2)):
        scene = Scene(n=n, width=4.0, ratio=ratio)
        pos = np.array([[1.0, 0.8], [3.0, 1.0]])[:n]
        res = relax(scene, pos)
        assert res.converged and res.max_force < scene.fmax
        expect = naive.floor_rest_height(scene.diameters, scene.masses, scene.gamma,
                                         scene.wall_energy)
        np.testing.assert_allclose(res.positions[:, 1], expect, rtol=0, atol=ANALYTIC_REST_ATOL)


def test_lone_small_disk_sinks_gamma_over_eight():
    scene = Scene(n=1, width=2.0)
    res = relax(scene, [[1.0, 0.9]])
    assert res.positions[0, 1] == pytest.approx(0.5 - scene.gamma / 8, abs=ANALYTIC_REST_ATOL)


def test_two_disk_column_between_close_walls():
    scene = Scene(n=2, width=1.3)
    d, m, g = scene.diameters, scene.masses, scene.gamma
    res = relax(scene, [[0.65, 0.7], [0.65, 1.9]])
    assert res.converged
    # the floor carries both weights, the pair the top disk's
    y_s = naive.floor_rest_height(d[0], m[0] + m[1], g, scene.wall_energy)
    r = naive.pair_rest_distance(0.5 * (d[0] + d[1]), m[1], g)
    assert res.positions[0, 1] == pytest.approx(y_s, abs=ANALYTIC_REST_ATOL)
    assert res.positions[1, 1] - res.positions[0, 1] == pytest.approx(r, abs=ANALYTIC_REST_ATOL)
    np.testing.assert_array_equal(res.positions[:, 0], [0.65, 0.65])


def test_a_gamma_sweep_compiles_nothing_new():
    scene = Scene(n=3, width=2.65)
    k = kernels(Walls.kernel_key, True, True, True)
    relax(scene, [[0.6, 0.6], [1.9, 0.7], [1.2, 2.0]])
    # the integrator is compiled inside its caller (jit_inline): its kernel is k.integrate
    impl = {"_newton": _finish._newton, "_forces": _forcefield._forces}
    impl["integrate"] = k.integrate  # one signature per boundary (other tests add one)
    before = {name: len(f.signatures) for name, f in impl.items()}
    for gamma in (1e-6, 1e-4, 1e-2):
        relax(scene.with_gamma(gamma), [[0.6, 0.6], [1.9, 0.7], [1.2, 2.0]])
    assert {name: len(f.signatures) for name, f in impl.items()} == before


def test_chunked_integrator_steps_as_one_plain_loop():
    # the integrator advances in compiled chunks between its checks: the trajectory must be
    # that of one velocity Verlet loop over the same force kernel, bit for bit
    scene = Scene(**N7)
    k, p = kernels_for(scene), scene.params
    dt = time_step(scene)
    start = run_trials(scene, 5, [0], Deposition(max_steps=1)).positions[0]
    pos, vel = start.copy(), np.zeros_like(start)
    # the network is looked at every 20 steps (newton_force infinite) and Newton, given no
    # iteration, always fails: the looks and their chunks must leave the trajectory alone
    status, steps, _ = k.integrate(pos, vel, p, dt, 2500, 1e9, np.inf, 20, 200, 0)
    assert (status, steps) == (BUDGET, 2500)

    def total_force(x, v):
        fc, ft = np.empty_like(x), np.empty_like(x)
        k.forces(x, v, p, fc, ft)
        return ft

    x, v = naive.velocity_verlet(total_force, start, np.zeros_like(start), 1.0 / p.mass[:, None],
                                 dt, 2500)
    np.testing.assert_array_equal(pos, x)
    np.testing.assert_array_equal(vel, v)
