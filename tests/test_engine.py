"""The deposition engine against independent oracles (issue: deposition engine)."""

import math
import pickle

import naive
import numba
import numpy as np
import pytest
from scipy import stats

from mspackings.enumerate import (Deposition, Scene, StartError, TimeStepError, acceptance_rate,
                                  fmax_floor, kernels_for, random_start, relax, run_trials,
                                  time_step, trial_rng)
from mspackings.enumerate import _finish, _forcefield, _integrator
from mspackings.enumerate import Params, Walls
from mspackings.enumerate._integrator import BUDGET
from mspackings.enumerate._kernels import kernels

N7 = dict(n=7, width=4.25314)


# --- Scene ---------------------------------------------------------------------------------
def test_scene_species_and_masses():
    s = Scene(**N7)
    assert s.diameters.tolist() == [1, 1, 1, 1, 1.252, 1.252, 1.252]
    assert s.species.tolist() == [0, 0, 0, 0, 1, 1, 1]
    np.testing.assert_allclose(s.masses, s.diameters**2)
    assert Scene(n=4, width=3).n_small == 2
    assert Scene(n=4, width=3, ratio=1.0).species.tolist() == [0, 0, 0, 0]
    assert Scene(n=1, width=1.01).diameters.tolist() == [1.0]


def test_scene_default_height_follows_the_40_percent_rule():
    s = Scene(**N7)
    assert s.height == s.width  # 38 % of the square
    s5 = Scene(n=5, width=2.65)
    area = np.sum(np.pi / 4 * s5.diameters**2)
    assert s5.height == pytest.approx(area / (0.4 * 2.65))
    assert area / (2.65 * 2.65) > 0.6  # docs/model.md: 69 % of the square


def test_scene_round_trips_through_a_dict():
    s = Scene(n=5, width=2.65, gamma=3e-7)
    d = s.to_dict()
    assert Scene.from_dict(d) == s
    import json
    assert Scene.from_dict(json.loads(json.dumps(d))) == s
    assert pickle.loads(pickle.dumps(s)) == s


@pytest.mark.parametrize("kwargs, word", [
    (dict(n=0, width=3), "n must be an integer >= 1"),
    (dict(n=2.5, width=3), "n must be an integer"),
    (dict(n=True, width=3), "n must be an integer"),
    (dict(n=3, width=1.2), "width must be a finite number > the largest diameter 1.252"),
    (dict(n=1, width=1.0), "width must be a finite number > the largest diameter 1"),
    (dict(n=3, width=3, ratio=0.9), "ratio must be a finite number >= 1"),
    (dict(n=3, width=3, gamma=0.0), "gamma must be in (0, 1]"),
    (dict(n=3, width=3, gamma=-1e-3), "gamma must be in (0, 1]"),
    (dict(n=3, width=3, gamma=math.inf), "gamma must be in (0, 1]"),
    (dict(n=3, width=3, gamma=math.nan), "gamma must be in (0, 1]"),
    (dict(n=3, width=math.nan), "width must be"),
    (dict(n=3, width=3, height=math.nan), "height must be"),
    (dict(n=3, width=3, damping=-1), "damping must be"),
    (dict(n=3, width=3, fmax=1e-16), "fmax must be a finite number >= 3.55e-15"),
    (dict(n=3, width=3, fmax=math.nan), "fmax must be"),
    (dict(n=3, width=3, boundary="periodic"), "boundary must be one of"),
])
def test_scene_rejects_bad_values_in_one_line(kwargs, word):
    with pytest.raises(ValueError) as err:
        Scene(**kwargs)
    assert word in str(err.value)
    assert "\n" not in str(err.value)


def test_fmax_floor_grows_with_the_cell():
    assert fmax_floor(4.25314) < 1e-14 < fmax_floor(9.0)
    with pytest.raises(ValueError, match="double-precision floor"):
        Scene(n=3, width=9.0)  # 1e-14 is below 8 ulp(9)
    Scene(n=3, width=9.0, fmax=2e-14)


# --- forces and energy ---------------------------------------------------------------------
def _random_overlapping(rng, n, width, diam, margin=1e-4):
    """Configurations with overlaps whose every distance is away from the contact edge."""
    while True:
        pos = np.stack([rng.uniform(0.3, width - 0.3, n), rng.uniform(0.3, 2.0, n)], axis=1)
        d = np.abs(np.linalg.norm(pos[:, None] - pos[None], axis=2) - 0.5 * (diam[:, None] + diam[None]))
        h = np.abs(np.concatenate([pos[:, 0], width - pos[:, 0], pos[:, 1]]) - np.tile(diam / 2, 3))
        iu = np.triu_indices(n, 1)
        overl = np.linalg.norm(pos[:, None] - pos[None], axis=2)[iu] < (0.5 * (diam[:, None] + diam[None]))[iu]
        if d[iu].min() > margin and h.min() > margin and overl.sum() >= 2:
            return pos


@pytest.mark.parametrize("walls", [True, False])
def test_forces_are_minus_the_gradient_of_an_independent_energy(rng, walls):
    scene = Scene(n=6, width=3.0, gamma=0.01)
    k = kernels(Walls.kernel_key, walls, walls, True)
    d, m = scene.diameters, scene.masses
    for _ in range(20):
        pos = _random_overlapping(rng, 6, 3.0, d)
        fc = np.empty_like(pos)
        p = Params(d, m, scene.cell.params, scene.gamma if walls else 0.0, 2.0, 0.25, scene.fmax)
        k.conservative_forces(pos, p, fc)
        ref = naive.fd_forces(pos, d, m, 3.0, scene.gamma, walls=walls)
        np.testing.assert_allclose(fc, ref, atol=1e-7)
        e = k.potential_energy(pos, p)
        assert e == pytest.approx(naive.energy(pos, d, m, 3.0, scene.gamma, walls=walls), rel=1e-12)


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
        d, m = scene.diameters, scene.masses
        pos = np.array([[1.0, 0.8], [3.0, 1.0]])[:n]
        res = relax(scene, pos)
        assert res.converged and res.max_force < scene.fmax
        a = d / 2
        expect = a * (1 - m * scene.gamma * a / scene.wall_energy)
        np.testing.assert_allclose(res.positions[:, 1], expect, rtol=0, atol=1e-13)


def test_lone_small_disk_sinks_gamma_over_eight():
    scene = Scene(n=1, width=2.0)
    res = relax(scene, [[1.0, 0.9]])
    assert res.positions[0, 1] == pytest.approx(0.5 - scene.gamma / 8, abs=1e-14)


def test_two_disk_column_between_close_walls():
    scene = Scene(n=2, width=1.3)
    d, m, g = scene.diameters, scene.masses, scene.gamma
    res = relax(scene, [[0.65, 0.7], [0.65, 1.9]])
    assert res.converged
    a_s, a_l = d / 2
    y_s = a_s * (1 - (m[0] + m[1]) * g * a_s / scene.wall_energy)
    s = a_s + a_l
    r = s * (1 - s * m[1] * g)  # pair force (1 - r/s)/s carries the weight of the top disk
    assert res.positions[0, 1] == pytest.approx(y_s, abs=1e-13)
    assert res.positions[1, 1] - res.positions[0, 1] == pytest.approx(r, abs=1e-13)
    np.testing.assert_array_equal(res.positions[:, 0], [0.65, 0.65])


# --- trials --------------------------------------------------------------------------------
def test_trials_are_deterministic_and_independent_of_the_batch_split():
    scene = Scene(n=4, width=2.65)
    whole = run_trials(scene, 11, range(12))
    parts = [run_trials(scene, 11, range(a, b)) for a, b in ((0, 5), (5, 6), (6, 12))]
    again = run_trials(scene, 11, [7, 3])
    for name in ("positions", "converged", "max_force", "steps"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert np.array_equal(getattr(whole, name), joined, equal_nan=True)
        assert np.array_equal(getattr(again, name), getattr(whole, name)[[7, 3]])
    assert whole.converged.all() and (whole.max_force < scene.fmax).all()
    other = run_trials(scene, 12, range(3))
    assert not np.array_equal(other.positions, whole.positions[:3])


def test_start_is_inside_the_box_without_overlaps():
    scene = Scene(n=7, width=4.25314)
    d = scene.diameters
    for k in range(50):
        p = random_start(scene, trial_rng(3, k))
        a = d / 2
        assert np.all(p[:, 0] >= a) and np.all(p[:, 0] <= scene.width - a)
        assert np.all(p[:, 1] >= a) and np.all(p[:, 1] <= scene.height - a)
        r = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(7) * 9
        assert np.all(r >= 0.5 * (d[:, None] + d[None]))


def test_start_sampler_matches_whole_configuration_rejection():
    """Same distribution as the literal method; the biased one-by-one method is told apart."""
    scene = Scene(n=3, width=2.65, height=3.0)
    d = scene.diameters
    m = 1500

    def stat(p):  # distance of a small disk from the large one: crowding shows in it
        return np.linalg.norm(p[0] - p[2])

    ours = np.array([stat(random_start(scene, trial_rng(5, k))) for k in range(m)])
    rng = np.random.default_rng(99)
    literal = np.array([stat(naive.rejection_start(rng, d, scene.width, scene.height))
                        for _ in range(m)])
    biased = np.array([stat(naive.one_by_one_start(rng, d, scene.width, scene.height))
                       for _ in range(m)])
    assert stats.ks_2samp(ours, literal).pvalue > 1e-3
    assert stats.ks_2samp(biased, literal).pvalue < 1e-3  # the test has the power to fail


def test_two_block_start_matches_whole_configuration_rejection():
    """The two-block sampler against the literal method where the blocks matter: N = 5, its two
    large disks one block and the three small ones the other, in a box where fewer than 1 in
    1000 whole configurations fit. Sampling error alone: every p-value is uniform; 1e-3 is the
    level. Keeping the first block and re-drawing only the second is biased and told apart."""
    scene = Scene(n=5, width=2.65, height=4.6)
    d = scene.diameters
    large = np.flatnonzero(d > 1.0)
    assert large.size == 2
    m = 2000

    def closest_large_small(p):  # how the blocks sit together
        small = np.flatnonzero(d == 1.0)
        return np.linalg.norm(p[:, large][:, :, None] - p[:, small][:, None], axis=3).min(
            axis=(1, 2))

    def large_pair(p):  # how a block sits in itself
        return np.linalg.norm(p[:, large[0]] - p[:, large[1]], axis=1)

    ours = np.array([random_start(scene, trial_rng(5, k)) for k in range(m)])
    literal = naive.rejection_starts(np.random.default_rng(99), d, scene.width, scene.height, m)
    biased = naive.keep_half_starts(np.random.default_rng(7), d, scene.width, scene.height, m,
                                    list(large))
    for stat in (closest_large_small, large_pair):
        assert stats.ks_2samp(stat(ours), stat(literal)).pvalue > 1e-3
    # the test has the power to fail
    assert stats.ks_2samp(closest_large_small(biased), closest_large_small(literal)).pvalue < 1e-3


def test_acceptance_rate_and_cap():
    rate, cap = acceptance_rate(Scene(**N7))
    assert 1e-5 < rate < 1e-3
    assert cap * rate > 14  # (1 - p)^cap < 1e-6


def test_unworkable_start_is_refused_with_a_workable_height():
    with pytest.raises(StartError) as err:
        random_start(Scene(n=7, width=4.25314, height=2.6), trial_rng(0, 0))
    msg = str(err.value)
    assert msg.startswith("height:") and "a height of" in msg and "\n" not in msg
    height = float(msg.split("a height of ")[1].split()[0])
    assert acceptance_rate(Scene(n=7, width=4.25314, height=height))[0] >= 1e-6


def test_bad_trial_arguments():
    scene = Scene(n=3, width=2.65)
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        run_trials(scene, -1, range(2))
    with pytest.raises(ValueError, match="trials must be"):
        run_trials(scene, 0, [1.5])
    with pytest.raises(ValueError, match="trials must be trial indices >= 0"):
        run_trials(scene, 0, [-1])
    with pytest.raises(ValueError, match=r"positions must have shape \(3, 2\)"):
        relax(scene, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="positions must be finite"):
        relax(scene, np.full((3, 2), np.nan))
    with pytest.raises(ValueError, match="max_steps must be an integer >= 1"):
        Deposition(max_steps=0)
    with pytest.raises(ValueError, match="time_step must be a positive"):
        Deposition(time_step=-1.0)


def test_too_large_a_time_step_is_reported_not_returned():
    scene = Scene(n=3, width=2.65)
    with pytest.raises(TimeStepError, match="time_step: the integration blew up"):
        run_trials(scene, 0, range(1), Deposition(time_step=1.0))


def test_unconverged_trials_are_returned_as_such():
    scene = Scene(n=3, width=2.65)
    out = run_trials(scene, 0, range(3), Deposition(max_steps=50))
    assert not out.converged.any() and (out.steps == 50).all()
    assert (out.max_force > scene.fmax).all()


@pytest.mark.parametrize("gamma", [1e-8, 0.1])
def test_stiff_and_soft_scenes_converge_to_fmax(gamma):
    scene = Scene(n=3, width=2.65, gamma=gamma)
    out = run_trials(scene, 2, range(4))
    assert out.converged.all()
    assert (out.max_force < scene.fmax).all()


def test_n1_and_n2_trials():
    for n in (1, 2):
        scene = Scene(n=n, width=2.65)
        out = run_trials(scene, 0, range(3))
        assert out.converged.all() and out.positions.shape == (3, n, 2)


def test_a_gamma_sweep_compiles_nothing_new():
    scene = Scene(n=3, width=2.65)
    k = kernels(Walls.kernel_key, True, True, True)
    relax(scene, [[0.6, 0.6], [1.9, 0.7], [1.2, 2.0]])
    impl = {"_integrate": _integrator._integrate, "_newton": _finish._newton,
            "_forces": _forcefield._forces}
    impl["integrate"] = k.integrate  # one signature per boundary (other tests add one)
    before = {name: len(f.signatures) for name, f in impl.items()}
    for gamma in (1e-6, 1e-4, 1e-2):
        relax(scene.with_gamma(gamma), [[0.6, 0.6], [1.9, 0.7], [1.2, 2.0]])
    assert {name: len(f.signatures) for name, f in impl.items()} == before


def test_time_step_follows_the_stiffest_contact():
    scene = Scene(**N7)
    assert scene.max_frequency == pytest.approx(math.sqrt(8.0))
    assert time_step(scene) == pytest.approx(2 * math.pi / math.sqrt(8) / 10)
    assert time_step(scene.with_gamma(1e-6)) == time_step(scene)


# --- the Newton finish never stops on a saddle (correctness issue) --------------------------
def _balanced_column(scene):
    """Two equal disks stacked on the floor, exactly in force balance (analytic).

    The floor carries both weights, ``2 g = eps_w (1 - h / a) / a``; the pair carries the top
    one, ``g = (1 - r / s) / s``. The top disk balanced on the bottom one is a saddle: the pair's
    stress term gives it a negative lateral stiffness.
    """
    g, a = scene.gravity, 0.5
    h = a * (1.0 - 2.0 * g * a / scene.wall_energy)
    r = 1.0 - g
    x = 0.5 * scene.width
    return np.array([[x, h], [x, h + r]])


def test_newton_refuses_a_balanced_saddle():
    from mspackings.stability import dynamical_matrix
    scene = Scene(n=2, width=3.0, ratio=1.0)
    k = kernels(Walls.kernel_key, True, True, True)
    column = _balanced_column(scene)
    fc = np.empty_like(column)
    assert math.sqrt(k.conservative_forces(column, scene.params, fc)) < 1e-15
    assert np.linalg.eigvalsh(dynamical_matrix(scene, column))[0] < -1e-4  # a saddle
    # started on the column itself Newton converges at once: only the curvature can refuse it
    trial = column.copy()
    assert not k.newton(trial, scene.params, 36)
    np.testing.assert_array_equal(trial, column)
    near = column + [[0.0, 0.0], [1e-5, 0.0]]  # Newton from here converges onto the column
    trial = near.copy()
    assert not k.newton(trial, scene.params, 36)
    np.testing.assert_array_equal(trial, near)  # refused: left as it was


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
    key = scene.cell.kernel_key  # a compile-time literal, as the kernels' closures pass it

    @numba.njit
    def settles_at(pos, vel, target, p, time_left):
        return _finish._settles_at(pos, vel, target, p, time_left, key, True, True, True)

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
    key = scene.cell.kernel_key

    @numba.njit
    def settles_at(pos, vel, target, p, time_left):
        return _finish._settles_at(pos, vel, target, p, time_left, key, True, True, True)

    floor_limit = math.sqrt(8.0) * g / 16  # 2 v / sqrt(8) < g / 8
    for v, expected in ((0.95 * floor_limit, True), (1.05 * floor_limit, False)):
        assert settles_at(rest, np.array([[v, 0.0]]), rest, scene.params, 1e9) is expected
    v = 1e-5
    reach = 0.5 / math.sqrt(scene.wall_energy)
    for slack, expected in ((5 * reach * v, True), (3 * reach * v, False)):
        narrow = Scene(n=1, width=1.0 + slack)
        at = np.array([[0.5 * narrow.width, 0.5 - g / 8]])
        assert settles_at(at, np.array([[v, 0.0]]), at, narrow.params, 1e9) is expected
        assert settles_at(at, np.array([[v, 0.0]]), at, narrow.params, 0.0)  # no time: no slide


@pytest.mark.parametrize("trial", [14, 130])
def test_trials_with_a_sliding_rattler_end_as_plain_md_does(trial):
    # seed 2009, N = 7: a rattler slides on the floor while the rest settles; the finish takes
    # the packing long before plain MD (whose rattler ends wherever it has slid to) stops
    from mspackings.stability import analyze
    scene = Scene(**N7)
    fast = run_trials(scene, 2009, [trial])
    slow = run_trials(scene, 2009, [trial], Deposition(newton=False))
    a, b = analyze(scene, fast.positions[0]), analyze(scene, slow.positions[0])
    assert a.n_rattlers > 0 and np.array_equal(a.rattlers, b.rattlers)
    assert a.contact_set() == b.contact_set()
    # two balanced points of one network, each below fmax = 1e-14, differ by about
    # fmax / lambda_min (the softest stiff eigenvalue, about 1e-4): 1e-10; 1e-9 is the
    # agreement the benchmark asks of every trial
    assert np.abs(fast.positions[0] - slow.positions[0])[~a.rattlers].max() <= 1e-9
    assert 2 * fast.steps[0] < slow.steps[0]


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
    x, v = start.copy(), np.zeros_like(start)
    fc, ft = np.empty_like(x), np.empty_like(x)
    k.forces(x, v, p, fc, ft)
    inv_m = 1.0 / p.mass[:, None]
    for _ in range(2500):
        v += 0.5 * dt * ft * inv_m
        x += dt * v
        k.forces(x, v, p, fc, ft)
        v += 0.5 * dt * ft * inv_m
    np.testing.assert_array_equal(pos, x)
    np.testing.assert_array_equal(vel, v)


@pytest.mark.parametrize("trial", [406, 1098, 2930])
def test_trials_near_a_saddle_end_as_plain_md_does(trial):
    # seed 1, N = 7: trials whose trajectories pass the saddle between a state and its mirror
    # image, a balanced point Newton converges to as readily as to a minimum
    from mspackings.stability import analyze, same_spectrum
    scene = Scene(**N7)
    fast = run_trials(scene, 1, [trial])
    slow = run_trials(scene, 1, [trial], Deposition(newton=False))
    a, b = analyze(scene, fast.positions[0]), analyze(scene, slow.positions[0])
    assert a.stable and b.stable
    assert a.contact_set() == b.contact_set() and same_spectrum(a.eigenvalues, b.eigenvalues)
    assert np.abs(fast.positions[0] - slow.positions[0])[~a.rattlers].max() <= 1e-9
    assert fast.steps[0] < slow.steps[0]  # the finish still shortened the trial


def test_no_converged_n7_trial_is_a_saddle():
    # the oracle is plain MD: on these 4000 trials it ends every one MS (measured in the
    # correctness issue), so the finish may leave neither a saddle nor any other non-MS packing
    from mspackings.stability import analyze, dynamical_matrix, zero_tolerance
    scene = Scene(**N7)
    out = run_trials(scene, 1, range(4000))
    assert out.converged.all()
    saddles, not_ms = [], []
    for k in range(4000):
        lam = np.linalg.eigvalsh(dynamical_matrix(scene, out.positions[k]))
        if lam[0] < -zero_tolerance(scene.gamma, max(abs(lam[0]), abs(lam[-1]))):
            saddles.append(k)
        if not analyze(scene, out.positions[k]).stable:
            not_ms.append(k)
    assert saddles == [] and not_ms == []
