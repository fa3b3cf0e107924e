"""Deposition trials: reproducible whatever the batch split, bad arguments refused in one line,
blow-ups reported, unconverged trials kept, extreme stiffness and tiny N handled."""

import numpy as np
import pytest

from mspackings.enumerate import (Deposition, Scene, TimeStepError, kernels_for, random_start,
                                  relax, run_trials)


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


def test_an_integer_time_step_runs_as_the_float_one():
    # an int dt would type the kernels' dt as int64: a compile of its own, and no cache reuse
    scene = Scene(n=3, width=2.65)
    dt = Deposition().step_size(scene)
    assert type(Deposition(time_step=1).step_size(scene)) is float
    assert type(dt) is float
    start = random_start(scene, np.random.default_rng(0))
    with pytest.raises(TimeStepError, match="dt = 1 is too large"):
        relax(scene, start.copy(), Deposition(time_step=1))
    signatures = kernels_for(scene).integrate.signatures
    assert all(str(sig[3]) == "float64" for sig in signatures), signatures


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
