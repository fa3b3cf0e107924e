"""Long runs, left out of the default selection: ``pytest -m slow``."""

import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene, random_start, relax, trial_rng

from mspackings.stability import analyze, stiffness_threshold

from stores import assert_same_store
from tolerances import SAME_PACKING

pytestmark = pytest.mark.slow


def test_newton_finish_agrees_with_plain_md_in_every_one_of_1000_trials():
    """Plain MD is the oracle: the finish may only shorten a trial, never change its outcome.

    Both paths run the same trajectory up to the switch; from there the settling motion decays
    onto the same minimum, so positions agree to the force threshold's resolution
    (``tolerances.SAME_PACKING``).
    """
    scene = Scene(n=7, width=4.25314)
    agree, failures = 0, []
    for k in range(1000):
        start = random_start(scene, trial_rng(2009, k))
        fast = relax(scene, start, Deposition())
        slow = relax(scene, start, Deposition(newton=False))
        assert fast.converged and slow.converged
        a, b = analyze(scene, fast.positions), analyze(scene, slow.positions)
        ok = (np.array_equal(a.rattlers, b.rattlers) and a.contact_set() == b.contact_set()
              and np.abs(fast.positions - slow.positions)[~a.rattlers].max() <= SAME_PACKING)
        agree += ok
        if not ok:
            failures.append((k, a.reason, b.reason))
    assert agree == 1000, failures


def test_stiffness_thresholds_of_n7_packings():
    from mspackings.enumerate import run_trials
    scene = Scene(n=7, width=4.25314)
    trials = run_trials(scene, 3, range(8))
    stars = []
    for p in trials.positions:
        if not analyze(scene, p).stable:
            continue
        path = stiffness_threshold(scene, p)
        if np.isnan(path.gamma_star):
            assert "lost on the way down" in path.reason
            continue
        assert path.gammas[0] == pytest.approx(1e-7)
        assert path.gamma_star >= scene.gamma * (1 - 1e-3)
        stars.append(path.gamma_star)
    assert len(stars) >= 3


def test_default_campaign_is_the_same_on_one_and_two_workers(tmp_path):
    from mspackings.workflows import run_campaign
    from mspackings.workflows._validate import DEFAULT_SCENE
    scene = Scene(**DEFAULT_SCENE)
    a = run_campaign(scene, tmp_path / "two", seed=0, workers=2)
    b = run_campaign(scene, tmp_path / "one", seed=0, workers=1, batch_size=100)
    assert a.saturated and (a.trials_done, a.n_states) == (b.trials_done, b.n_states)
    assert_same_store(tmp_path / "two", tmp_path / "one")
