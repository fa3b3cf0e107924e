"""The Scene: species, masses, the start box, validation, the fmax floor and the time step."""

import json
import math
import pickle

import numpy as np
import pytest

from mspackings.enumerate import Scene, fmax_floor, time_step

from tolerances import ROUNDING

N7 = dict(n=7, width=4.25314)


def test_scene_species_and_masses():
    s = Scene(**N7)
    assert s.diameters.tolist() == [1, 1, 1, 1, 1.252, 1.252, 1.252]
    assert s.species.tolist() == [0, 0, 0, 0, 1, 1, 1]
    np.testing.assert_allclose(s.masses, s.diameters**2, rtol=ROUNDING)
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


def test_time_step_follows_the_stiffest_contact():
    scene = Scene(**N7)
    assert scene.max_frequency == pytest.approx(math.sqrt(8.0))
    assert time_step(scene) == pytest.approx(2 * math.pi / math.sqrt(8) / 10)
    assert time_step(scene.with_gamma(1e-6)) == time_step(scene)


def test_with_gamma_is_the_scene_built_with_that_gamma():
    import dataclasses
    scene = Scene(n=5, width=3.1, ratio=1.3, gamma=1e-3, damping=0.5)
    for gamma in (1e-8, 0.37, 1.0):
        fast, built = scene.with_gamma(gamma), dataclasses.replace(scene, gamma=gamma)
        assert fast == built and fast.to_dict() == built.to_dict()
        for a, b in zip(fast.params, built.params):
            assert np.array_equal(np.asarray(a), np.asarray(b))
        assert fast.gravity == gamma and fast.contact_force_threshold == built.contact_force_threshold
    for bad in (0.0, -1e-3, 1.5, float("nan")):
        with pytest.raises(ValueError, match="gamma"):
            scene.with_gamma(bad)
