"""The uniform random start against whole-configuration rejection, written literally; its
acceptance rate, cap and refusal of an unworkable box."""

import naive
import numpy as np
import pytest
from scipy import stats

from mspackings.enumerate import Scene, StartError, acceptance_rate, random_start, trial_rng

from tolerances import P_LEVEL

N7 = dict(n=7, width=4.25314)


def test_start_is_inside_the_box_without_overlaps():
    scene = Scene(**N7)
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
    assert stats.ks_2samp(ours, literal).pvalue > P_LEVEL
    assert stats.ks_2samp(biased, literal).pvalue < P_LEVEL  # the test has the power to fail


def test_two_block_start_matches_whole_configuration_rejection():
    """The two-block sampler against the literal method where the blocks matter: N = 5, its two
    large disks one block and the three small ones the other, in a box where fewer than 1 in
    1000 whole configurations fit. Sampling error alone: every p-value is uniform. Keeping the
    first block and re-drawing only the second is biased and told apart."""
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
        assert stats.ks_2samp(stat(ours), stat(literal)).pvalue > P_LEVEL
    # the test has the power to fail
    assert stats.ks_2samp(closest_large_small(biased), closest_large_small(literal)).pvalue \
        < P_LEVEL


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
