"""The energy model written once (docs/model.md, *Interactions*) and the boundary object.

The laws are checked against central differences of their energies at step ``H``: a central
difference has truncation error ``h^2 V''' / 6`` (first derivative) and ``h^2 V'''' / 12``
(second), plus rounding ``eps V / h`` and ``eps V / h^2``. The laws are quadratic in r inside
the contact, ``V = (1/2)(1 - r/s)^2``: V''' = 0 there, so only rounding is left
(``tolerances.FD_LAW_FORCE_ATOL`` and ``FD_LAW_STIFFNESS_ATOL`` say how much).
"""

import numpy as np
import pytest

from mspackings.enumerate import (BOUNDARIES, Scene, Walls, pair_energy, pair_force,
                                  pair_stiffness, pair_stress, pair_touches, wall_energy,
                                  wall_force, wall_stiffness)

from tolerances import FD_LAW_FORCE_ATOL, FD_LAW_STIFFNESS_ATOL

H = 1e-5


def _d1(f, x):
    return (f(x + H) - f(x - H)) / (2 * H)


def _d2(f, x):
    return (f(x + H) - 2 * f(x) + f(x - H)) / (H * H)


@pytest.mark.parametrize("s", [1.0, 1.126, 1.252])
@pytest.mark.parametrize("frac", [0.9, 0.99, 0.999])
def test_pair_law_is_the_derivative_of_its_energy(s, frac):
    r = frac * s
    energy = lambda x: pair_energy(x, s)  # noqa: E731
    assert pair_touches(r * r, s) and not pair_touches(s * s * 1.0001, s)
    assert pair_force(r, s) == pytest.approx(-_d1(energy, r), abs=FD_LAW_FORCE_ATOL)
    assert pair_stiffness(s) == pytest.approx(_d2(energy, r), abs=FD_LAW_STIFFNESS_ATOL)
    # the stress term is V'(r) / r
    assert pair_stress(pair_force(r, s), r) == pytest.approx(_d1(energy, r) / r,
                                                           abs=FD_LAW_FORCE_ATOL)


@pytest.mark.parametrize("a", [0.5, 0.626])
@pytest.mark.parametrize("frac", [0.9, 0.99, 0.999])
@pytest.mark.parametrize("eps_w", [0.5, 2.0])
def test_wall_law_is_the_derivative_of_its_energy(a, frac, eps_w):
    h = frac * a
    energy = lambda x: wall_energy(x, a, eps_w)  # noqa: E731
    assert wall_force(h, a, eps_w) == pytest.approx(-_d1(energy, h),
                                                    abs=FD_LAW_FORCE_ATOL * eps_w)
    assert wall_stiffness(a, eps_w) == pytest.approx(_d2(energy, h),
                                                     abs=FD_LAW_STIFFNESS_ATOL * eps_w)
    assert wall_stiffness(0.5, eps_w) == 4 * eps_w  # 4 eps_w / sigma_s^2 for a small disk


def test_laws_keep_the_kernels_expressions():
    # bit for bit what the kernels always computed (the stores' digests depend on it)
    r, s, h, a, e = 0.987654321, 1.126, 0.4321, 0.626, 2.0
    assert pair_force(r, s) == (1.0 - r / s) / s
    assert pair_energy(r, s) == 0.5 * (1.0 - r / s) * (1.0 - r / s)
    assert wall_force(h, a, e) == e * (1.0 - h / a) / a


def test_mirror_twice_is_the_identity_and_images_count(rng):
    cell = Walls(4.25314)
    pos = rng.uniform(0.5, 3.7, size=(7, 2))
    # width - (width - x) is x up to one rounding of width - x: half an ulp of the width
    np.testing.assert_allclose(cell.mirror(cell.mirror(pos)), pos, rtol=0, atol=np.spacing(4.25314))
    grid = np.array([[0.5, 1.0], [1.25, 2.0]])  # exactly representable differences: exact
    np.testing.assert_array_equal(Walls(4.0).mirror(Walls(4.0).mirror(grid)), grid)
    assert not np.array_equal(cell.mirror(pos), pos)
    assert len(cell.images(pos, False)) == 1 and len(cell.images(pos, True)) == 2
    np.testing.assert_array_equal(cell.images(pos, True)[1], cell.mirror(pos))
    np.testing.assert_array_equal(cell.mirror(pos)[:, 1], pos[:, 1])


def test_wall_gaps_of_a_disk_at_a_known_point():
    cell = Walls(3.0)
    np.testing.assert_array_equal(cell.wall_gaps([0.75, 0.5]), [0.75, 2.25, 0.5])
    np.testing.assert_array_equal(cell.wall_gaps([[0.75, 0.5]], floor=0.25), [[0.75, 2.25, 0.25]])
    np.testing.assert_array_equal(cell.displacement([1.0, 2.0], [0.25, 0.5]), [0.75, 1.5])


def test_scene_builds_its_boundary_and_bundle():
    scene = Scene(n=7, width=4.25314)
    assert BOUNDARIES[scene.boundary] is Walls and scene.cell == Walls(4.25314)
    assert scene.cell.zero_modes == 0
    assert scene.max_frequency == pytest.approx(np.sqrt(8.0))
    p = scene.params
    assert (p.cell, p.g, p.eps_w, p.b, p.fmax) == ((scene.width,), scene.gamma, 2.0, 0.25, 1e-14)
    assert p.diam is scene.diameters and p.mass is scene.masses
